"""Training stable-baselines3 agents on the vo-gym envs (the ``rl`` extra).

A run is described by a YAML file per env id under ``scripts/hyperparams/`` (in the manner of
rl-baselines3-zoo): the algorithm, the env id and its keyword arguments, wrappers, the number of
vectorised envs, the budget and the algorithm's hyperparameters (see :data:`DEFAULTS` for every key).
Command-line overrides (``--set key=value``, dotted keys for nested ones) are applied on top. Each run
directory holds::

    config.yml        the resolved configuration (rewritten at every start or resume)
    command.txt       the command lines that started and resumed the run, one per line
    versions.json     Python, vo-gym, SB3, torch, gymnasium, numpy versions
    summary.json      steps, wall time and steps per second of each session (appended per session)
    checkpoints/      model_<steps>_steps.zip (and the replay buffer for off-policy algorithms)
    eval/             best_model.zip and evaluations.npz from the evaluation callback
    tb/               TensorBoard logs (one run per algorithm; a resumed run continues its curve)
    model.zip         the final model

``train(config, out, resume=True)`` resumes from the newest complete checkpoint when the directory has
one, continuing the step count (``reset_num_timesteps=False``), the TensorBoard curve and the
evaluation history. An interrupted session (Ctrl-C) saves a checkpoint at the step it reached.

Wrappers are named in the configuration, in the order they are applied, each either a name or a
one-key mapping ``{name: {kwarg: value}}``:

- ``fitness_reward``: :class:`vo_gym.sim.wrappers.FitnessReward` (``unreached_penalty``),
- ``rescale_action``: :class:`vo_gym.sim.wrappers.RescaleLambda`, λ in [0, 1] as an action in [-1, 1],
- ``collision_penalty``: :class:`CollisionPenalty` (``penalty``), an extra cost of a contact,
- ``residual_lambda``: :class:`ResidualLambda` (``base``, ``scale``), λ = base + scale * a for a in [-1, 1],
- ``flatten``: gymnasium's ``FlattenObservation``.

Every env also gets ``info["is_success"] = info["reached"]`` on its last step (so that the evaluation
callback logs a success rate) and a ``Monitor``.
"""

from __future__ import annotations

import copy
import inspect
import json
import os
import platform
import re
import sys
import time
import warnings
import zipfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from vo_gym.core.io import write_text_atomic

__all__ = [
    "ALGOS",
    "OFF_POLICY",
    "DEFAULTS",
    "HYPERPARAMS_DIR",
    "WRAPPERS",
    "load_config",
    "validate_config",
    "apply_overrides",
    "make_env",
    "make_vec",
    "train",
    "TrainResult",
    "CollisionPenalty",
    "ResidualLambda",
    "SuccessInfo",
    "latest_checkpoint",
    "load_model",
    "load_run",
    "versions",
    "command_line",
]

HYPERPARAMS_DIR = Path(__file__).resolve().parent.parent / "scripts" / "hyperparams"

#: Every key of a run configuration, with its default.
DEFAULTS: dict[str, Any] = {
    "algo": "ppo",  # ppo, sac, td3, a2c, ddpg
    "env_id": None,  # a registered id, e.g. vo_gym/VirtualObstacle-v0
    "env_kwargs": {},  # keyword arguments of gym.make
    "wrappers": [],  # names (or {name: kwargs}) from WRAPPERS, applied in order
    "n_envs": 1,  # vectorised training envs
    "vec_env": "dummy",  # dummy (one process) or subproc (SubprocVecEnv, spawn)
    "policy": "MlpPolicy",
    "total_timesteps": 10_000,  # env steps over all vectorised envs
    "hyperparams": {},  # keyword arguments of the SB3 algorithm
    "eval_freq": 2_000,  # env steps between evaluations (0: none)
    "n_eval_episodes": 10,
    "eval_seed": 10_000,  # the evaluation env is reset with this seed before every evaluation
    "checkpoint_freq": 5_000,  # env steps between checkpoints (0: only the final one is skipped too)
    "seed": 0,  # training env k is seeded seed + k; the algorithm with seed
    "device": "cpu",
    "normalize_reward": False,  # SB3 VecNormalize of the rewards only (the policy's inputs are unchanged)
    "torch_threads": 1,  # torch.set_num_threads during training (small MLPs: 1 is fastest; 0: torch's default)
}

ALGOS = ("ppo", "sac", "td3", "a2c", "ddpg")
OFF_POLICY = frozenset({"sac", "td3", "ddpg"})
_MAX_SEED = 2**32 - 1
_SAFE_ON_RESUME = ("algo", "env_id", "env_kwargs", "wrappers", "policy", "hyperparams")


def _require_sb3():
    try:
        import stable_baselines3 as sb3
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ValueError(
            "training needs stable-baselines3: pip install torch && pip install 'vo-gym[rl]'"
        ) from exc
    return sb3


def _algos() -> dict[str, type]:
    sb3 = _require_sb3()
    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3, "a2c": sb3.A2C, "ddpg": sb3.DDPG}


def _env_file_name(env_id: str) -> str:
    return env_id.split("/")[-1].split(":")[-1]


# -- configuration -----------------------------------------------------------------------------------


def load_config(path_or_env_id: str | Path) -> dict[str, Any]:
    """The run configuration from a YAML file, or from ``scripts/hyperparams/<name>.yml``.

    ``path_or_env_id`` is a path to a ``.yml``/``.yaml`` file, an env id (``vo_gym/LambdaTuning-v0``
    selects ``LambdaTuning-v0.yml``) or the name of a file in ``scripts/hyperparams/`` without its
    suffix (``VirtualObstacle-v0-moving``). Missing keys take their :data:`DEFAULTS`.
    """
    import yaml

    p = Path(path_or_env_id)
    if p.suffix not in (".yml", ".yaml"):
        p = HYPERPARAMS_DIR / f"{_env_file_name(str(path_or_env_id))}.yml"
    if not p.is_file():
        known = sorted(x.stem for x in HYPERPARAMS_DIR.glob("*.yml"))
        raise ValueError(
            f"config {str(path_or_env_id)!r}: no file {str(p)!r}; expected a YAML file or one of the "
            f"env configs {known}"
        )
    try:
        data = yaml.safe_load(p.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"config {str(p)!r} is malformed YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ValueError(f"config {str(p)!r} must be a mapping of keys to values, got {type(data).__name__}")
    return validate_config({**copy.deepcopy(DEFAULTS), **_numeric(data)}, source=str(p))


def _wrapper_spec(item: Any, source: str) -> tuple[str, dict[str, Any]]:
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


def _check_seed(name: str, v: Any, source: str, room: int = 1) -> None:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= v <= _MAX_SEED - room:
        raise ValueError(f"{source}: {name} must be a whole number in [0, {_MAX_SEED - room}], got {v!r}")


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
            raise ValueError(f"{source}: {key} must be a whole number >= {low}, got {v!r}")
    _check_seed("seed", cfg["seed"], source, room=int(cfg["n_envs"]))
    _check_seed("eval_seed", cfg["eval_seed"], source)
    if cfg["vec_env"] not in ("dummy", "subproc"):
        raise ValueError(f"{source}: vec_env must be 'dummy' or 'subproc', got {cfg['vec_env']!r}")
    for key in ("env_kwargs", "hyperparams"):
        if not isinstance(cfg[key], dict):
            raise ValueError(f"{source}: {key} must be a mapping, got {cfg[key]!r}")
    if not isinstance(cfg["wrappers"], list):
        raise ValueError(
            f"{source}: wrappers must be a list of names from {sorted(WRAPPERS)}, got {cfg['wrappers']!r}"
        )
    for w in cfg["wrappers"]:
        _wrapper_spec(w, source)
    if not isinstance(cfg["policy"], str):
        raise ValueError(f"{source}: policy must be a policy name such as 'MlpPolicy', got {cfg['policy']!r}")
    if not isinstance(cfg["normalize_reward"], bool):
        raise ValueError(f"{source}: normalize_reward must be true or false, got {cfg['normalize_reward']!r}")
    t = cfg["torch_threads"]
    if isinstance(t, bool) or not isinstance(t, (int, np.integer)) or t < 0:
        raise ValueError(
            f"{source}: torch_threads must be a whole number >= 0 (0: torch's default), got {t!r}"
        )
    if not isinstance(cfg["device"], str):
        raise ValueError(f"{source}: device must be a torch device name such as 'cpu', got {cfg['device']!r}")
    return cfg


def apply_overrides(cfg: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Apply ``key=value`` overrides; dotted keys reach into mappings (``hyperparams.learning_rate=1e-3``);
    values are parsed as YAML (numbers, booleans, lists, ``{a: 1}`` mappings)."""
    import yaml

    out = copy.deepcopy(cfg)
    for item in overrides:
        key, sep, raw = str(item).partition("=")
        if not sep or not key.strip():
            raise ValueError(f"override {item!r} must look like key=value (e.g. hyperparams.gamma=0.99)")
        try:
            value = _numeric(yaml.safe_load(raw))
        except yaml.YAMLError as exc:
            raise ValueError(f"override {item!r}: the value is not valid YAML: {exc}") from exc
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


_ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu", "silu", "gelu")


def _linear_schedule(initial: float) -> Callable[[float], float]:
    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial

    return schedule


def _sb3_kwargs(algo_cls: type, algo: str, hyperparams: Mapping[str, Any]) -> dict[str, Any]:
    """The YAML hyperparameters as keyword arguments of ``algo_cls``: ``lin_3e-4`` becomes a linear
    schedule, ``train_freq: [1, episode]`` a tuple, ``policy_kwargs.activation_fn: tanh`` a torch class."""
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
                f"hyperparams.{key}={value!r}: not a parameter of {algo}; expected some of {sorted(valid - reserved)}"
            )
        if isinstance(value, str) and value.startswith("lin_"):
            try:
                value = _linear_schedule(float(value[4:]))
            except ValueError:
                raise ValueError(f"hyperparams.{key}={value!r}: a schedule must look like lin_3e-4") from None
        if key == "train_freq" and isinstance(value, list):
            value = tuple(value)
        if key == "policy_kwargs":
            if not isinstance(value, Mapping):
                raise ValueError(f"hyperparams.policy_kwargs must be a mapping, got {value!r}")
            value = dict(value)
            act = value.get("activation_fn")
            if isinstance(act, str):
                if act not in _ACTIVATIONS:
                    raise ValueError(
                        f"hyperparams.policy_kwargs.activation_fn must be one of {list(_ACTIVATIONS)}, got {act!r}"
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


# -- envs -------------------------------------------------------------------------------------------


def _rescale_action(env: gym.Env, **kwargs: Any) -> gym.Env:
    from vo_gym.sim.wrappers import RescaleLambda

    return RescaleLambda(env, **kwargs)


def _fitness_reward(env: gym.Env, **kwargs: Any) -> gym.Env:
    from vo_gym.sim.wrappers import FitnessReward

    return FitnessReward(env, **kwargs)


def _flatten(env: gym.Env, **kwargs: Any) -> gym.Env:
    from gymnasium.wrappers import FlattenObservation

    return FlattenObservation(env, **kwargs)


class CollisionPenalty(gym.Wrapper):
    """Subtracts ``penalty`` from the reward of a step with a contact (``info["collided"]``).

    On top of :class:`vo_gym.sim.wrappers.FitnessReward`, whose unreached penalty is the same for a
    collision as for a local minimum, it makes a collision worse than getting stuck: the paper's
    F charges a collision only through ``d``, and an episode that ends on contact has a short path
    (a small partial F), so without it hitting an obstacle can pay better than oscillating in a
    local minimum.
    """

    def __init__(self, env: gym.Env, penalty: float = 100.0) -> None:
        super().__init__(env)
        from vo_gym.core.config import check_real

        self.penalty = check_real("penalty", penalty, nonnegative=True)

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if info.get("collided", False):
            reward = float(reward) - self.penalty
        return obs, reward, terminated, truncated, info


class ResidualLambda(gym.ActionWrapper):
    """Actions ``a`` in [-1, 1] for ``lam = clip(base + scale * a, 0, 1)``: λ chosen around ``base``.

    An agent whose mean action starts at 0 (SB3 initialises its action layer that way) then starts
    from the static λ ``base`` (e.g. the best static λ) and learns when to depart from it, instead
    of starting from λ = 0.5 with noise over the whole range.
    """

    def __init__(self, env: gym.Env, base: float = 0.2, scale: float = 0.5) -> None:
        super().__init__(env)
        from vo_gym.core.config import check_real

        space = env.action_space
        if not isinstance(space, gym.spaces.Box) or space.shape != (1,):
            raise ValueError(f"ResidualLambda expects a Box action space of shape (1,), got {space!r}")
        self.base = check_real("base", base, nonnegative=True)
        self.scale = check_real("scale", scale, positive=True)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def action(self, action: Any) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (1,) or not np.isfinite(a[0]):
            raise ValueError(f"action must be one finite number in [-1, 1], got {action!r}")
        lam = min(max(self.base + self.scale * min(max(float(a[0]), -1.0), 1.0), 0.0), 1.0)
        return np.array([lam], dtype=np.float32)


WRAPPERS: dict[str, Callable[..., gym.Env]] = {
    "rescale_action": _rescale_action,
    "fitness_reward": _fitness_reward,
    "collision_penalty": CollisionPenalty,
    "residual_lambda": ResidualLambda,
    "flatten": _flatten,
}


class SuccessInfo(gym.Wrapper):
    """Sets ``info["is_success"]`` from ``info["reached"]`` on an episode's last step (SB3's
    ``EvalCallback`` and ``Monitor`` read that key)."""

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if (terminated or truncated) and "reached" in info:
            info["is_success"] = bool(info["reached"])
        return obs, reward, terminated, truncated, info


def make_env(
    env_id: str,
    env_kwargs: Mapping[str, Any] | None = None,
    wrappers: Sequence[Any] = (),
) -> gym.Env:
    """``gym.make`` the env, apply its wrappers (in order), then :class:`SuccessInfo` and a ``Monitor``.

    ``env_id`` may carry its module (``vo_gym:vo_gym/LambdaTuning-v0``) so that spawned workers import
    the package that registers it.
    """
    from stable_baselines3.common.monitor import Monitor

    try:
        env = gym.make(env_id, **dict(env_kwargs or {}))
    except TypeError as exc:
        raise ValueError(f"env_kwargs {dict(env_kwargs or {})!r} do not fit {env_id!r}: {exc}") from exc
    for item in wrappers:
        name, kwargs = _wrapper_spec(item, "wrappers")
        env = WRAPPERS[name](env, **kwargs)
    return Monitor(SuccessInfo(env), info_keywords=())


def _qualified(env_id: str) -> str:
    return env_id if ":" in env_id or not env_id.startswith("vo_gym/") else f"vo_gym:{env_id}"


def make_vec(
    cfg: Mapping[str, Any], n_envs: int | None = None, seed: int | None = None, vec_env: str | None = None
):
    """The vectorised env of a configuration (``SubprocVecEnv`` with ``vec_env: subproc`` and more than
    one env; spawned workers). Env ``k`` is seeded ``seed + k`` at its first reset."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    n = int(n_envs or cfg["n_envs"])
    fn = partial(make_env, _qualified(cfg["env_id"]), dict(cfg["env_kwargs"]), list(cfg["wrappers"]))
    kind = vec_env or cfg["vec_env"]
    if kind == "subproc" and n > 1:
        fn().close()  # fail here, with the env's own message, rather than in a worker
        venv = SubprocVecEnv([fn] * n, start_method="spawn")
    else:
        venv = DummyVecEnv([fn] * n)
    venv.seed(int(cfg["seed"] if seed is None else seed))
    return venv


# -- checkpoints ------------------------------------------------------------------------------------


def _checkpoints(out: str | Path) -> list[tuple[int, Path]]:
    found = []
    for p in (Path(out) / "checkpoints").glob("model_*_steps.zip"):
        m = re.fullmatch(r"model_(\d+)_steps\.zip", p.name)
        if m:
            found.append((int(m.group(1)), p))
    return sorted(found, reverse=True)


def latest_checkpoint(out: str | Path) -> Path | None:
    """The newest complete ``checkpoints/model_<steps>_steps.zip`` of a run directory, or None.

    A checkpoint cut short (not a readable zip archive, e.g. when the process was killed while
    writing it) is skipped with a warning.
    """
    for _, p in _checkpoints(out):
        try:
            with zipfile.ZipFile(p) as zf:
                if "data" in zf.namelist():
                    return p
        except (zipfile.BadZipFile, OSError):
            pass
        warnings.warn(f"skipping the incomplete checkpoint {str(p)!r}", stacklevel=2)
    return None


def _replay_buffer_of(ckpt: Path) -> Path:
    return ckpt.with_name(ckpt.name.replace("model_", "model_replay_buffer_").replace(".zip", ".pkl"))


def _vecnormalize_of(ckpt: Path) -> Path:
    return ckpt.with_name(ckpt.name.replace("model_", "model_vecnormalize_").replace(".zip", ".pkl"))


def _save_model(model: Any, path: Path) -> None:
    """``model.save`` through a temporary file and ``os.replace`` (a reader never sees half a zip)."""
    tmp = path.with_name(f".{path.stem}.tmp.zip")
    model.save(str(tmp))
    os.replace(tmp, path)


def _save_checkpoint(model: Any, out: Path, algo: str) -> Path:
    path = out / "checkpoints" / f"model_{model.num_timesteps}_steps.zip"
    path.parent.mkdir(parents=True, exist_ok=True)
    # the buffer and the reward statistics first: a complete model zip implies complete companions
    if algo in OFF_POLICY:
        buf = _replay_buffer_of(path)
        tmp = buf.with_name(f".{buf.name}.tmp.pkl")
        model.save_replay_buffer(str(tmp))
        os.replace(tmp, buf)
    norm = model.get_vec_normalize_env()
    if norm is not None:
        vn = _vecnormalize_of(path)
        tmp = vn.with_name(f".{vn.name}.tmp.pkl")
        norm.save(str(tmp))
        os.replace(tmp, vn)
    _save_model(model, path)
    return path


def versions() -> dict[str, str]:
    """The versions of the software a model was trained with."""
    import stable_baselines3
    import torch

    import vo_gym

    return {
        "python": platform.python_version(),
        "vo_gym": vo_gym.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "gymnasium": gym.__version__,
        "numpy": np.__version__,
        "platform": platform.platform(),
    }


# -- callbacks --------------------------------------------------------------------------------------


def _callbacks(cfg: Mapping[str, Any], out: Path, eval_env: Any, n_envs: int, resume: bool):
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback

    class _Checkpoints(CheckpointCallback):
        """Checkpoints written atomically (model and replay buffer)."""

        def _on_step(self) -> bool:
            if self.n_calls % self.save_freq == 0:
                _save_checkpoint(self.model, out, cfg["algo"])
            return True

    class _Eval(EvalCallback):
        """``EvalCallback`` on the same episodes every time (the eval env is re-seeded), which keeps
        the evaluation history of a resumed run."""

        def _init_callback(self) -> None:
            super()._init_callback()
            path = out / "eval" / "evaluations.npz"
            if resume and path.is_file():
                old = np.load(path)
                self.evaluations_timesteps = old["timesteps"].tolist()
                self.evaluations_results = old["results"].tolist()
                self.evaluations_length = old["ep_lengths"].tolist()
                if "successes" in old.files:
                    self.evaluations_successes = old["successes"].tolist()
                if len(self.evaluations_results):
                    self.best_mean_reward = float(np.max(np.mean(old["results"], axis=1)))

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.seed(int(cfg["eval_seed"]))
            return super()._on_step()

    class _EpisodeInfo(BaseCallback):
        """Logs the mean of ``reached``, ``collided`` and (finite) ``fitness`` of finished episodes."""

        def __init__(self) -> None:
            super().__init__()
            self._acc: dict[str, list[float]] = {"reached": [], "collided": [], "fitness": []}

        def _on_step(self) -> bool:
            for done, info in zip(self.locals.get("dones", ()), self.locals.get("infos", ())):
                if not done:
                    continue
                for k in ("reached", "collided"):
                    if k in info:
                        self._acc[k].append(float(info[k]))
                f = info.get("fitness")
                if f is not None and np.isfinite(f):
                    self._acc["fitness"].append(float(f))
            return True

        def _on_rollout_end(self) -> None:
            for k, v in self._acc.items():
                if v:
                    self.logger.record(f"episode/{k}", float(np.mean(v[-100:])))
                    del v[:-100]

    callbacks = [_EpisodeInfo()]
    if cfg["checkpoint_freq"]:
        callbacks.append(_Checkpoints(save_freq=max(1, cfg["checkpoint_freq"] // n_envs), save_path=str(out)))
    if cfg["eval_freq"]:
        callbacks.append(
            _Eval(
                eval_env,
                n_eval_episodes=cfg["n_eval_episodes"],
                eval_freq=max(1, cfg["eval_freq"] // n_envs),
                log_path=str(out / "eval"),
                best_model_save_path=str(out / "eval"),
                deterministic=True,
                verbose=0,
            )
        )
    return callbacks


# -- training ---------------------------------------------------------------------------------------


def command_line(subcommand: str, args: Any) -> str:
    """The ``vo-gym`` command equivalent to parsed ``args`` (every option spelled out), for command.txt.

    Built from the parsed namespace rather than ``sys.argv``, so that it is right however the command
    was started (``vo-gym``, ``python scripts/train.py``, ``vo_gym.app.cli.main([...])``).
    """
    import shlex

    parts = ["vo-gym", subcommand]
    for key, value in vars(args).items():
        if key in ("func", "command") or value is None or value is False:
            continue
        flag = "--" + key.replace("_", "-")
        if value is True:
            parts.append(flag)
        elif isinstance(value, (list, tuple)):
            for v in value:
                parts += [flag, str(v)]
        else:
            parts += [flag, str(value)]
    return shlex.join(parts)


@dataclass
class TrainResult:
    """The outcome of :func:`train`.

    Attributes:
        model: the trained SB3 model.
        out: the run directory.
        num_timesteps: env steps trained in total (over every session of the run).
        resumed_from: the checkpoint this session started from (None: from scratch).
        session_steps: env steps trained in this session.
        wall_time: seconds of this session's learning.
    """

    model: Any
    out: Path
    num_timesteps: int
    resumed_from: Path | None
    session_steps: int = 0
    wall_time: float = 0.0

    @property
    def model_path(self) -> Path:
        return self.out / "model.zip"


def load_model(path: str | Path, algo: str, env: Any = None, device: str = "cpu"):
    """Load a saved SB3 model of algorithm ``algo`` (``ppo``, ``sac``, ...)."""
    algos = _algos()
    if algo not in algos:
        raise ValueError(f"algo must be one of {sorted(algos)}, got {algo!r}")
    p = Path(path)
    if not p.is_file() and not p.with_suffix(".zip").is_file():
        raise ValueError(f"model file {str(p)!r} does not exist")
    return algos[algo].load(str(p), env=env, device=device)


def load_run(run: str | Path, which: str = "final") -> tuple[Any, dict[str, Any]]:
    """The model and the configuration of a run directory (or of a model zip inside one).

    ``which``: ``final`` (``model.zip``), ``best`` (``eval/best_model.zip``) or ``latest`` (the newest
    checkpoint). A path to a ``.zip`` file loads that file with the ``config.yml`` of its run directory.
    """
    import yaml

    p = Path(run)
    if p.suffix == ".zip":
        model_path = p
        run_dir = p.parent if (p.parent / "config.yml").is_file() else p.parent.parent
    else:
        run_dir = p
        if which == "final":
            model_path = p / "model.zip"
        elif which == "best":
            model_path = p / "eval" / "best_model.zip"
        elif which == "latest":
            model_path = latest_checkpoint(p) or p / "checkpoints" / "model_<none>_steps.zip"
        else:
            raise ValueError(f"which must be 'final', 'best' or 'latest', got {which!r}")
    cfg_path = run_dir / "config.yml"
    if not cfg_path.is_file():
        raise ValueError(
            f"run {str(run)!r}: no config.yml in {str(run_dir)!r}; expected a run directory of vo-gym train"
        )
    if not model_path.is_file():
        raise ValueError(f"run {str(run)!r}: no model file {str(model_path)!r}")
    cfg = validate_config(
        {**copy.deepcopy(DEFAULTS), **yaml.safe_load(cfg_path.read_text())}, source=str(cfg_path)
    )
    return load_model(model_path, cfg["algo"], device=cfg["device"]), cfg


def train(
    cfg: Mapping[str, Any],
    out: str | Path,
    *,
    resume: bool = True,
    command: str | None = None,
    progress_bar: bool = False,
    verbose: int = 0,
) -> TrainResult:
    """Train (or resume) the run of ``cfg`` in directory ``out``; returns the model and its step count.

    With ``resume`` and a checkpoint in ``out``, training continues from the newest checkpoint up to
    ``total_timesteps`` in all (a budget already reached trains no further). The configuration must
    then agree with the saved one on ``algo, env_id, env_kwargs, wrappers, policy, hyperparams``.
    Without ``resume``, a new run starts at step 0; an earlier run's ``checkpoints/``, ``eval/``,
    ``model.zip`` and ``summary.json`` in ``out`` are renamed ``<name>.replaced-<time>`` (kept, out
    of the way of later resumes).
    """
    import yaml

    cfg = validate_config({**copy.deepcopy(DEFAULTS), **copy.deepcopy(dict(cfg))})
    algos = _algos()
    algo_cls = algos[cfg["algo"]]
    kwargs = _sb3_kwargs(algo_cls, cfg["algo"], cfg["hyperparams"])  # fail before writing anything
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out must be a directory, got the file {str(out)!r}")
    out.mkdir(parents=True, exist_ok=True)
    ckpt = latest_checkpoint(out) if resume else None
    if ckpt is not None and (out / "config.yml").is_file():
        saved = yaml.safe_load((out / "config.yml").read_text()) or {}
        for key in _SAFE_ON_RESUME:
            if saved.get(key, DEFAULTS[key]) != cfg[key]:
                raise ValueError(
                    f"cannot resume {str(out)!r}: it was trained with {key}={saved.get(key)!r}, the "
                    f"configuration asks for {cfg[key]!r} (use another --out, or --no-resume)"
                )
    if not resume:
        # a fresh run must not later resume from an old one's steps: its results are moved aside, not lost
        stamp = time.strftime("%Y%m%d-%H%M%S")
        for name in ("checkpoints", "eval", "model.zip", "summary.json"):
            old = out / name
            if old.exists():
                os.replace(old, out / f"{name}.replaced-{stamp}")
    write_text_atomic(out / "config.yml", yaml.safe_dump(cfg, sort_keys=False))
    line = command if command is not None else " ".join(sys.argv)
    with open(out / "command.txt", "a") as fh:
        fh.write(line + "\n")
    write_text_atomic(out / "versions.json", json.dumps(versions(), indent=2) + "\n")

    if cfg["torch_threads"]:
        import torch

        torch.set_num_threads(int(cfg["torch_threads"]))
    venv = make_vec(cfg)
    eval_env = make_vec(cfg, n_envs=1, seed=cfg["eval_seed"], vec_env="dummy") if cfg["eval_freq"] else None
    if cfg["normalize_reward"]:
        from stable_baselines3.common.vec_env import VecNormalize

        stats = _vecnormalize_of(ckpt) if ckpt is not None else None
        if stats is not None and stats.is_file():
            venv = VecNormalize.load(str(stats), venv)
        else:
            if stats is not None:
                warnings.warn(f"no reward statistics {str(stats)!r}: resuming with fresh ones", stacklevel=2)
            gamma = float(cfg["hyperparams"].get("gamma", 0.99))
            venv = VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=gamma)
        if eval_env is not None:  # the evaluation reports raw returns
            eval_env = VecNormalize(eval_env, training=False, norm_obs=False, norm_reward=False)
    try:
        if ckpt is not None:
            model = algo_cls.load(str(ckpt), env=venv, device=cfg["device"])
            model.tensorboard_log = str(out / "tb")
            model.verbose = verbose
            buf = _replay_buffer_of(ckpt)
            if cfg["algo"] in OFF_POLICY:
                if buf.is_file():
                    model.load_replay_buffer(str(buf))
                else:
                    warnings.warn(f"no replay buffer {str(buf)!r}: resuming with an empty one", stacklevel=2)
        else:
            try:
                model = algo_cls(
                    cfg["policy"],
                    venv,
                    seed=cfg["seed"],
                    verbose=verbose,
                    device=cfg["device"],
                    tensorboard_log=str(out / "tb"),
                    **kwargs,
                )
            except (TypeError, ValueError, AssertionError) as exc:
                raise ValueError(f"{cfg['algo']} with hyperparams {cfg['hyperparams']!r}: {exc}") from exc
        start_steps = int(model.num_timesteps)
        callbacks = _callbacks(cfg, out, eval_env, venv.num_envs, resume=ckpt is not None)
        remaining = cfg["total_timesteps"] - start_steps
        t0 = time.perf_counter()
        interrupted = False
        if remaining > 0:
            from stable_baselines3.common.callbacks import CallbackList

            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="Training and eval env are not of the same type")
                try:
                    model.learn(
                        total_timesteps=remaining,
                        callback=CallbackList(callbacks),
                        reset_num_timesteps=ckpt is None,
                        tb_log_name=cfg["algo"],
                        progress_bar=progress_bar,
                    )
                except KeyboardInterrupt:
                    interrupted = True
        wall = time.perf_counter() - t0
        # a checkpoint at the step count reached, so that a resume (or a larger budget) continues here
        if cfg["checkpoint_freq"] or interrupted:
            _save_checkpoint(model, out, cfg["algo"])
        if not interrupted:
            _save_model(model, out / "model.zip")
        session = {
            "started_at_step": start_steps,
            "num_timesteps": int(model.num_timesteps),
            "wall_time_s": round(wall, 2),
            "steps_per_s": round((model.num_timesteps - start_steps) / wall, 1) if wall > 0 else None,
            "resumed_from": None if ckpt is None else str(ckpt),
            "interrupted": interrupted,
            "n_envs": venv.num_envs,
        }
        summary_path = out / "summary.json"
        sessions = json.loads(summary_path.read_text()) if summary_path.is_file() and resume else []
        write_text_atomic(summary_path, json.dumps([*sessions, session], indent=2) + "\n")
        if interrupted:
            raise KeyboardInterrupt
    finally:
        venv.close()
        if eval_env is not None:
            eval_env.close()
    return TrainResult(
        model=model,
        out=out,
        num_timesteps=int(model.num_timesteps),
        resumed_from=ckpt,
        session_steps=int(model.num_timesteps) - start_steps,
        wall_time=wall,
    )
