"""Run configurations of ``vo-gym train``: the YAML files, their keys, the wrapper names.

A run is described by a YAML file (in the manner of rl-baselines3-zoo): the algorithm, the env id and
its keyword arguments, wrappers, the number of vectorised envs, the budget and the algorithm's
hyperparameters (see :data:`DEFAULTS` for every key). The configurations shipped with vo-gym are
package data, ``vo_gym/agents/rl/hyperparams/<name>.yml``, read with :mod:`importlib.resources` (so that
they are found in a wheel as in the checkout): :func:`load_config` takes such a name, an env id (which
selects ``<EnvName>.yml``) or the path of any YAML file. Command-line overrides (``--set key=value``,
dotted keys for nested ones) are applied on top by :func:`apply_overrides`.

Wrappers are named in the configuration, in the order they are applied, each either a name or a
one-key mapping ``{name: {kwarg: value}}`` (:data:`WRAPPERS`; the classes are in
:mod:`vo_gym.sim.wrappers`):

- ``fitness_reward``: :class:`~vo_gym.sim.wrappers.FitnessReward` (``unreached_penalty``),
- ``rescale_action``: :class:`~vo_gym.sim.wrappers.RescaleLambda`, λ in [0, 1] as an action in [-1, 1],
- ``collision_penalty``: :class:`~vo_gym.sim.wrappers.CollisionPenalty` (``penalty``),
- ``residual_lambda``: :class:`~vo_gym.sim.wrappers.ResidualLambda` (``base``, ``scale``),
- ``flatten``: gymnasium's ``FlattenObservation``;
- ``frame_stack``: :class:`~vo_gym.sim.wrappers.FrameStack` (``n``), the last ``n`` observations;
- ``discrete_lambda``: :class:`~vo_gym.sim.wrappers.DiscreteLambda` (``values``), λ from a list.

``vec_env`` is ``dummy`` (SB3's ``DummyVecEnv``), ``subproc`` (``SubprocVecEnv``) or ``native`` (the native
vector env of ``VirtualObstacle-v0`` or ``LambdaTuning-v0``, :func:`vo_gym.agents.rl.vec_env.native_vec_env`,
whose wrappers are the vector versions of the same ones (:data:`VECTOR_WRAPPERS`), applied in the same order;
an env without a ``vector_entry_point`` is refused).

Needs pyyaml (the ``rl`` extra); a missing one is reported in one line by
:func:`vo_gym.core.extras.require`.
"""

from __future__ import annotations

import copy
import importlib.resources
import inspect
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import FlattenObservation

from vo_gym.agents.pool import MAX_WORKERS
from vo_gym.agents.rl.schema import ACTIVATIONS, check_device, check_hyperparams
from vo_gym.agents.rl.seeds import EVAL_SEED
from vo_gym.core import datafiles
from vo_gym.core.config import shown
from vo_gym.core.extras import require
from vo_gym.sim import wrappers as sim_wrappers

__all__ = [
    "ALGOS",
    "OFF_POLICY",
    "DEFAULTS",
    "WRAPPERS",
    "VECTOR_WRAPPERS",
    "ACTION_WRAPPERS",
    "VEC_ENVS",
    "SAFE_ON_RESUME",
    "POLICIES",
    "MAX_N_ENVS",
    "MAX_EVAL_EPISODES",
    "config_names",
    "zoo_file",
    "hyperparams_file",
    "read_yaml",
    "load_config",
    "validate_config",
    "apply_overrides",
    "wrapper_spec",
    "apply_wrappers",
    "check_native_env",
    "algo_class",
    "sb3_kwargs",
    "ACTION_NOISES",
]

#: Every key of a run configuration, with its default.
DEFAULTS: dict[str, Any] = {
    "algo": "ppo",  # ppo, sac, td3, a2c, ddpg
    "env_id": None,  # a registered id, e.g. vo_gym/VirtualObstacle-v0
    "env_kwargs": {},  # keyword arguments of gym.make
    "wrappers": [],  # names (or {name: kwargs}) from WRAPPERS, applied in order
    "n_envs": 1,  # vectorised training envs
    # dummy (one process), subproc (SubprocVecEnv, spawn) or native (the env's own vector env)
    "vec_env": "dummy",
    "policy": "MlpPolicy",
    "total_timesteps": 10_000,  # env steps over all vectorised envs
    "hyperparams": {},  # keyword arguments of the SB3 algorithm
    "eval_freq": 2_000,  # env steps between evaluations (0: none)
    "n_eval_episodes": 10,
    "eval_seed": EVAL_SEED,  # the evaluation env is reset with this seed before every evaluation
    "checkpoint_freq": 5_000,  # env steps between checkpoints (0: none, and no final one)
    "seed": 0,  # training env k is seeded seed + k; the algorithm with seed
    "device": "cpu",
    "normalize_reward": False,  # SB3 VecNormalize of the rewards only (the policy's inputs are unchanged)
    # torch.set_num_threads during training (small MLPs: 1 is fastest; 0: torch's default)
    "torch_threads": 1,
}

ALGOS = ("ppo", "sac", "td3", "a2c", "ddpg")
OFF_POLICY = frozenset({"sac", "td3", "ddpg"})
#: The keys a resumed run must share with the run it continues.
SAFE_ON_RESUME = ("algo", "env_id", "env_kwargs", "wrappers", "policy", "hyperparams")
_MAX_SEED = 2**32 - 1
#: The policies a configuration may name (SB3's; the envs observe flat vectors).
POLICIES = ("MlpPolicy",)
#: The most vectorised envs of one run (``n_envs``; ``vec_env: subproc`` starts a process each and is capped
#: by :data:`vo_gym.agents.pool.MAX_WORKERS`): their memory, and the time of making them.
MAX_N_ENVS: int = 1024
#: The most episodes of one evaluation during training (``n_eval_episodes``).
MAX_EVAL_EPISODES: int = 100_000


def _yaml() -> ModuleType:
    return require("yaml", "rl", "reading training configurations", package="pyyaml")


#: The wrapper names of a configuration's ``wrappers`` list and what they apply.
WRAPPERS: dict[str, Callable[..., gym.Env]] = {
    "rescale_action": sim_wrappers.RescaleLambda,
    "fitness_reward": sim_wrappers.FitnessReward,
    "collision_penalty": sim_wrappers.CollisionPenalty,
    "residual_lambda": sim_wrappers.ResidualLambda,
    "flatten": FlattenObservation,
    "frame_stack": sim_wrappers.FrameStack,
    "discrete_lambda": sim_wrappers.DiscreteLambda,
}

#: The vector version of each wrapper that has one, for ``vec_env: native`` (the same transforms on a
#: gymnasium vector env; ``flatten`` has none: the envs' observations are flat already).
VECTOR_WRAPPERS: dict[str, Callable[..., gym.vector.VectorEnv]] = {
    "rescale_action": sim_wrappers.RescaleLambdaVector,
    "fitness_reward": sim_wrappers.FitnessRewardVector,
    "collision_penalty": sim_wrappers.CollisionPenaltyVector,
    "residual_lambda": sim_wrappers.ResidualLambdaVector,
    "frame_stack": sim_wrappers.FrameStackVector,
    "discrete_lambda": sim_wrappers.DiscreteLambdaVector,
}

#: The wrappers that change the action.
ACTION_WRAPPERS = ("rescale_action", "residual_lambda", "discrete_lambda")

VEC_ENVS = ("dummy", "subproc", "native")


# -- the files ---------------------------------------------------------------------------------------


def _hyperparams_dir() -> Any:
    return importlib.resources.files("vo_gym.agents.rl") / "hyperparams"


def zoo_file(algo: str) -> Path:
    """The rl-baselines3-zoo hyperparameter file of ``algo`` shipped with vo-gym (``ppo`` or ``sac``),
    for ``python -m rl_zoo3.train --algo ALGO --env vo_gym/... --gym-packages vo_gym --conf-file FILE``.
    Its ``env_wrapper`` lists name the wrappers of :mod:`vo_gym.sim.wrappers`."""
    res = _hyperparams_dir() / "zoo" / f"{algo}.yml"
    if not res.is_file():
        known = sorted(p.name[:-4] for p in (_hyperparams_dir() / "zoo").iterdir() if p.name.endswith(".yml"))
        raise ValueError(f"no rl-zoo3 hyperparameter file for algo {algo!r}; expected one of {known}")
    return Path(str(res))


def config_names() -> list[str]:
    """The names of the configurations shipped with vo-gym (``LambdaTuning-v0``, ...)."""
    return sorted(p.name[: -len(".yml")] for p in _hyperparams_dir().iterdir() if p.name.endswith(".yml"))


def hyperparams_file(name: str) -> Any:
    """The shipped configuration ``name`` (an env id selects ``<EnvName>.yml``) as an
    :mod:`importlib.resources` traversable; raises ``ValueError`` listing the known names."""
    stem = str(name).split("/")[-1].split(":")[-1]
    res = _hyperparams_dir() / f"{stem}.yml"
    if not stem or not res.is_file():
        raise ValueError(
            f"config {str(name)!r}: no such file, and not one of the configurations shipped with "
            f"vo-gym {config_names()}; expected a YAML file or one of those names"
        )
    return res


def read_yaml(source: Any, what: str = "config") -> dict[str, Any]:
    """A YAML mapping from a path (or an :mod:`importlib.resources` traversable).

    Raises ``ValueError`` in one line naming the file for an unreadable file, malformed YAML, a file
    beyond the caps of :mod:`vo_gym.core.datafiles` (its size, nesting and values) or a document that is
    not a mapping (an empty file is an empty mapping).
    """
    _yaml()
    name = str(source)
    if hasattr(source, "read_bytes") and not isinstance(source, Path):  # a shipped configuration
        try:
            raw = source.read_bytes()
        except (OSError, FileNotFoundError) as exc:
            raise ValueError(f"{what} {name!r} cannot be read: {exc.__class__.__name__}: {exc}") from None
    else:
        p = Path(source)
        if p.is_dir():
            raise ValueError(f"{what} {name!r} is a directory, expected a YAML file")
        if not p.exists():
            raise ValueError(f"{what} {name!r}: no such file")
        raw = datafiles.read_bytes(p, what)
    data = datafiles.parse(raw, "yaml", f"{what} {name!r}")
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ValueError(f"{what} {name!r} must be a mapping of keys to values, got {type(data).__name__}")
    return data


def load_config(path_or_name: str | Path) -> dict[str, Any]:
    """The run configuration from a YAML file, or one shipped with vo-gym.

    ``path_or_name`` is a path to a YAML file (any existing file, or a name ending in ``.yml`` or
    ``.yaml``), an env id (``vo_gym/LambdaTuning-v0`` selects ``LambdaTuning-v0.yml``) or the name of
    a shipped configuration (``VirtualObstacle-v0-moving``, see :func:`config_names`). Missing keys
    take their :data:`DEFAULTS`; every key is checked (:func:`validate_config`).
    """
    p = Path(path_or_name)
    source: Any = p if (p.suffix in (".yml", ".yaml") or p.is_file()) else hyperparams_file(str(path_or_name))
    data = read_yaml(source)
    return validate_config({**copy.deepcopy(DEFAULTS), **_numeric(data)}, source=str(source))


# -- checks ------------------------------------------------------------------------------------------


def wrapper_spec(item: Any, source: str = "wrappers") -> tuple[str, dict[str, Any]]:
    """``(name, kwargs)`` of one entry of a ``wrappers`` list (a name or ``{name: {kwargs}}``)."""
    if isinstance(item, str):
        name, kwargs = item, {}
    elif isinstance(item, Mapping) and len(item) == 1:
        name, kwargs = next(iter(item.items()))
        kwargs = {} if kwargs is None else kwargs
        if not isinstance(kwargs, Mapping):
            raise ValueError(
                f"{source}: wrapper {name!r} takes a mapping of keyword arguments, got {kwargs!r}"
            )
    else:
        raise ValueError(f"{source}: a wrapper must be a name or {{name: {{kwargs}}}}, got {item!r}")
    if name not in WRAPPERS:
        raise ValueError(f"{source}: unknown wrapper {name!r}; expected one of {sorted(WRAPPERS)}")
    return str(name), dict(kwargs)


def apply_wrappers(env: gym.Env, wrappers: Sequence[Any], source: str = "wrappers") -> gym.Env:
    """``env`` wrapped by each entry of ``wrappers``, in order."""
    for item in wrappers:
        name, kwargs = wrapper_spec(item, source)
        env = WRAPPERS[name](env, **kwargs)
    return env


def check_native_env(env_id: str) -> str:
    """``env_id`` (a ``module:`` prefix dropped) if it is registered with a ``vector_entry_point``.

    Otherwise a one-line ``ValueError`` naming the ``vec_env: native`` option. An id that is not
    registered is left to ``gym.make``'s own error (returned as it is).
    """
    name = str(env_id).split(":")[-1]
    try:
        spec = gym.spec(name)
    except gym.error.Error:
        return name
    if spec.vector_entry_point is None:
        raise ValueError(
            "vec_env: native needs an env with a native vector env (a vector_entry_point, as "
            f"vo_gym/VirtualObstacle-v0 and vo_gym/LambdaTuning-v0 have); {name!r} has none: use vec_env: "
            "dummy or subproc"
        )
    return name


def _check_seed(name: str, v: Any, source: str, room: int = 1) -> None:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= v <= _MAX_SEED - room:
        raise ValueError(
            f"{source}: {name} must be a whole number in [0, {_MAX_SEED - room}], got {shown(v)}"
        )


def validate_config(cfg: dict[str, Any], source: str = "config") -> dict[str, Any]:
    """Check every key of a run configuration; raises ``ValueError`` naming the key and the value."""
    unknown = sorted(set(cfg) - set(DEFAULTS))
    if unknown:
        raise ValueError(f"{source}: unknown key(s) {unknown}; expected some of {sorted(DEFAULTS)}")
    if cfg["algo"] not in ALGOS:
        raise ValueError(f"{source}: algo must be one of {list(ALGOS)}, got {cfg['algo']!r}")
    if not isinstance(cfg["env_id"], str) or not cfg["env_id"]:
        raise ValueError(f"{source}: env_id must be a registered env id, got {cfg['env_id']!r}")
    for key in ("n_envs", "total_timesteps", "n_eval_episodes", "eval_freq", "checkpoint_freq"):
        v = cfg[key]
        low = 0 if key.endswith("freq") else 1
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
            raise ValueError(f"{source}: {key} must be a whole number >= {low}, got {shown(v)}")
    if cfg["vec_env"] not in VEC_ENVS:
        raise ValueError(f"{source}: vec_env must be one of {list(VEC_ENVS)}, got {shown(cfg['vec_env'])}")
    # the caps before the seed's range, which depends on n_envs
    cap, attr = (
        (MAX_WORKERS, "vo_gym.agents.pool.MAX_WORKERS: a process each")
        if cfg["vec_env"] == "subproc"
        else (MAX_N_ENVS, "vo_gym.agents.rl.config.MAX_N_ENVS")
    )
    if cfg["n_envs"] > cap:
        raise ValueError(
            f"{source}: n_envs must be <= {cap} with vec_env: {cfg['vec_env']} ({attr}), got "
            f"{shown(cfg['n_envs'])}; to go beyond, raise {attr.split(':')[0]}"
        )
    if cfg["n_eval_episodes"] > MAX_EVAL_EPISODES:
        raise ValueError(
            f"{source}: n_eval_episodes must be <= {MAX_EVAL_EPISODES} "
            f"(vo_gym.agents.rl.config.MAX_EVAL_EPISODES), got {shown(cfg['n_eval_episodes'])}; to go "
            "beyond, raise it"
        )
    _check_seed("seed", cfg["seed"], source, room=int(cfg["n_envs"]))
    _check_seed("eval_seed", cfg["eval_seed"], source)
    if cfg["vec_env"] == "native":
        try:
            check_native_env(cfg["env_id"])
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from None
    for key in ("env_kwargs", "hyperparams"):
        if not isinstance(cfg[key], dict):
            raise ValueError(f"{source}: {key} must be a mapping, got {cfg[key]!r}")
    if not isinstance(cfg["wrappers"], list):
        raise ValueError(
            f"{source}: wrappers must be a list of names from {sorted(WRAPPERS)}, got {cfg['wrappers']!r}"
        )
    for w in cfg["wrappers"]:
        wrapper_spec(w, source)
    if cfg["policy"] not in POLICIES:
        raise ValueError(
            f"{source}: policy must be one of {list(POLICIES)} (vo-gym's envs observe flat vectors: "
            f"CnnPolicy wants images, MultiInputPolicy dict observations), got {shown(cfg['policy'])}"
        )
    if not isinstance(cfg["normalize_reward"], bool):
        raise ValueError(f"{source}: normalize_reward must be true or false, got {cfg['normalize_reward']!r}")
    t = cfg["torch_threads"]
    if isinstance(t, bool) or not isinstance(t, (int, np.integer)) or t < 0:
        raise ValueError(
            f"{source}: torch_threads must be a whole number >= 0 (0: torch's default), got {t!r}"
        )
    check_device(cfg["device"], source)
    check_hyperparams(cfg["algo"], cfg["hyperparams"], source)
    return cfg


def apply_overrides(cfg: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Apply ``key=value`` overrides; dotted keys reach into mappings (``hyperparams.learning_rate=1e-3``);
    values are parsed as YAML (numbers, booleans, lists, ``{a: 1}`` mappings)."""
    _yaml()
    out = copy.deepcopy(cfg)
    for item in overrides:
        key, sep, raw = str(item).partition("=")
        if not sep or not key.strip():
            raise ValueError(f"override {item!r} must look like key=value (e.g. hyperparams.gamma=0.99)")
        value = _numeric(datafiles.parse(raw, "yaml", f"override {shown(str(item))}: the value"))
        parts = key.strip().split(".")
        if parts[0] not in DEFAULTS or any(not p for p in parts):
            raise ValueError(f"override {item!r}: unknown key {key!r}; expected one of {sorted(DEFAULTS)}")
        node = out
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ValueError(f"override {item!r}: {part!r} is not a mapping")
        node[parts[-1]] = value
    return validate_config(out, source="overrides")


# -- hyperparameters as SB3 wants them ----------------------------------------------------------------

_FLOAT = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)[eE][+-]?\d+")


def _numeric(value: Any) -> Any:
    """``"1e-3"`` as the float ``0.001`` (YAML 1.1 reads exponents without a dot as strings)."""
    if isinstance(value, str) and _FLOAT.fullmatch(value.strip()):
        return float(value)
    if isinstance(value, list):
        return [_numeric(v) for v in value]
    if isinstance(value, dict):
        return {k: _numeric(v) for k, v in value.items()}
    return value


def _sb3() -> ModuleType:
    return require("stable_baselines3", "rl", "training and loading policies", package="stable-baselines3")


def algo_class(algo: str) -> type:
    """The stable-baselines3 class of ``algo`` (``ppo``, ``sac``, ``td3``, ``a2c``, ``ddpg``)."""
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    sb3 = _sb3()
    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3, "a2c": sb3.A2C, "ddpg": sb3.DDPG}[algo]


_ACTIVATIONS = ACTIVATIONS


def _linear_schedule(initial: float) -> Callable[[float], float]:
    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial

    return schedule


#: The kinds of ``hyperparams.action_noise`` (off-policy algorithms): SB3's noise classes by name.
ACTION_NOISES = ("normal", "ornstein_uhlenbeck")


def _action_noise(value: Any, action_space: Any) -> Any:
    """``action_noise: {normal: sigma}`` (or ``ornstein_uhlenbeck``), checked; SB3's noise object with the
    action space's shape when ``action_space`` is given, else None (a check only)."""
    if not (isinstance(value, Mapping) and len(value) == 1):
        raise ValueError(
            f"hyperparams.action_noise must be one of {list(ACTION_NOISES)} with its sigma, e.g. "
            f"{{normal: 0.1}}, got {value!r}"
        )
    kind, sigma = next(iter(value.items()))
    if kind not in ACTION_NOISES:
        raise ValueError(f"hyperparams.action_noise: {kind!r} is not one of {list(ACTION_NOISES)}")
    if isinstance(sigma, bool) or not isinstance(sigma, (int, float)) or not 0 < sigma < float("inf"):
        raise ValueError(
            f"hyperparams.action_noise.{kind} must be a number > 0 (the noise's sigma), got {sigma!r}"
        )
    if action_space is None:
        return None
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    shape = action_space.shape
    cls = NormalActionNoise if kind == "normal" else OrnsteinUhlenbeckActionNoise
    return cls(mean=np.zeros(shape), sigma=float(sigma) * np.ones(shape))


def sb3_kwargs(
    algo_cls: type, algo: str, hyperparams: Mapping[str, Any], action_space: Any = None
) -> dict[str, Any]:
    """The YAML hyperparameters as keyword arguments of ``algo_cls``: ``lin_3e-4`` becomes a linear
    schedule, ``train_freq: [1, episode]`` a tuple, ``policy_kwargs.activation_fn: tanh`` a torch class,
    ``action_noise: {normal: 0.1}`` SB3's Gaussian exploration noise of that sigma (``ornstein_uhlenbeck``
    too) for the shape of ``action_space``; without ``action_space`` (checking a configuration, loading a
    policy to act) the noise is checked and left out."""
    import torch.nn as nn

    valid = {p for p in inspect.signature(algo_cls.__init__).parameters if not p.startswith("_")}
    valid -= {"self", "policy", "env"}
    reserved = {"seed", "device", "verbose", "tensorboard_log"}
    out: dict[str, Any] = {}
    for key, value in _numeric(dict(hyperparams)).items():
        if key in reserved:
            raise ValueError(
                f"hyperparams.{key}: set it as the top-level key of the config, not a hyperparameter"
            )
        if key not in valid:
            raise ValueError(
                f"hyperparams.{key}={value!r}: not a parameter of {algo}; expected some of "
                f"{sorted(valid - reserved)}"
            )
        if isinstance(value, str) and value.startswith("lin_"):
            try:
                value = _linear_schedule(float(value[4:]))
            except ValueError:
                raise ValueError(f"hyperparams.{key}={value!r}: a schedule must look like lin_3e-4") from None
        if key == "train_freq" and isinstance(value, list):
            value = tuple(value)
        if key == "action_noise":
            value = _action_noise(value, action_space)
            if value is None:
                continue
        if key == "policy_kwargs":
            if not isinstance(value, Mapping):
                raise ValueError(f"hyperparams.policy_kwargs must be a mapping, got {value!r}")
            value = dict(value)
            act = value.get("activation_fn")
            if isinstance(act, str):
                if act not in _ACTIVATIONS:
                    raise ValueError(
                        f"hyperparams.policy_kwargs.activation_fn must be one of {list(_ACTIVATIONS)}, got "
                        f"{act!r}"
                    )
                value["activation_fn"] = {
                    "tanh": nn.Tanh,
                    "relu": nn.ReLU,
                    "elu": nn.ELU,
                    "leaky_relu": nn.LeakyReLU,
                    "silu": nn.SiLU,
                    "gelu": nn.GELU,
                }[act]
        out[key] = value
    return out
