"""Training stable-baselines3 agents on the vo-gym envs (the ``rl`` extra).

A run is described by a YAML file per env id under ``scripts/hyperparams/`` (in the manner of
rl-baselines3-zoo): the algorithm, the env id and its keyword arguments, wrappers, the number of
vectorised envs, the budget and the algorithm's hyperparameters. Command-line overrides
(``--set key=value``) are applied on top. Each run directory holds::

    config.yml        the resolved configuration
    command.txt       the command line that started (or resumed) the run
    versions.json     Python, vo-gym, SB3, torch, gymnasium, numpy versions
    checkpoints/      model_<steps>_steps.zip (and the replay buffer for off-policy algorithms)
    eval/             best_model.zip and evaluations.npz from the evaluation callback
    tb/               TensorBoard logs
    model.zip         the final model

``train(config, out, resume=True)`` resumes from the newest checkpoint when the directory has one,
continuing the step count (``reset_num_timesteps=False``).
"""

from __future__ import annotations

import copy
import json
import os
import platform
import re
import sys
import tempfile
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = [
    "ALGOS",
    "HYPERPARAMS_DIR",
    "load_config",
    "apply_overrides",
    "make_env",
    "make_vec",
    "train",
    "TrainResult",
    "latest_checkpoint",
    "load_model",
]

HYPERPARAMS_DIR = Path(__file__).resolve().parent.parent / "scripts" / "hyperparams"

DEFAULTS: dict[str, Any] = {
    "algo": "ppo",
    "env_id": None,
    "env_kwargs": {},
    "wrappers": [],
    "n_envs": 1,
    "vec_env": "dummy",
    "policy": "MlpPolicy",
    "total_timesteps": 10_000,
    "hyperparams": {},
    "eval_freq": 2_000,
    "n_eval_episodes": 10,
    "eval_seed": 10_000,
    "checkpoint_freq": 5_000,
    "seed": 0,
    "device": "cpu",
}


def _require_sb3():
    try:
        import stable_baselines3 as sb3
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ValueError(
            "training needs stable-baselines3: pip install torch==2.13.0 && pip install 'vo-gym[rl]'"
        ) from exc
    return sb3


def _algos() -> dict[str, type]:
    sb3 = _require_sb3()
    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3, "a2c": sb3.A2C, "ddpg": sb3.DDPG}


ALGOS = ("ppo", "sac", "td3", "a2c", "ddpg")
OFF_POLICY = {"sac", "td3", "ddpg"}


def _env_file_name(env_id: str) -> str:
    return env_id.split("/")[-1].split(":")[-1]


def load_config(path_or_env_id: str | Path) -> dict[str, Any]:
    """The run configuration from a YAML file, or from ``scripts/hyperparams/<EnvName>.yml`` by env id."""
    import yaml

    p = Path(path_or_env_id)
    if not p.suffix:
        p = HYPERPARAMS_DIR / f"{_env_file_name(str(path_or_env_id))}.yml"
    if not p.is_file():
        known = sorted(x.stem for x in HYPERPARAMS_DIR.glob("*.yml"))
        raise ValueError(f"config {str(path_or_env_id)!r}: no file {str(p)!r}; known env configs: {known}")
    try:
        data = yaml.safe_load(p.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"config {str(p)!r} is malformed YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ValueError(f"config {str(p)!r} must be a mapping, got {type(data).__name__}")
    return validate_config({**copy.deepcopy(DEFAULTS), **data}, source=str(p))


def validate_config(cfg: dict[str, Any], source: str = "config") -> dict[str, Any]:
    unknown = sorted(set(cfg) - set(DEFAULTS))
    if unknown:
        raise ValueError(f"{source}: unknown key(s) {unknown}; expected some of {sorted(DEFAULTS)}")
    if cfg["algo"] not in ALGOS:
        raise ValueError(f"{source}: algo must be one of {list(ALGOS)}, got {cfg['algo']!r}")
    if not isinstance(cfg["env_id"], str) or not cfg["env_id"]:
        raise ValueError(f"{source}: env_id must be a registered env id, got {cfg['env_id']!r}")
    for key in ("n_envs", "total_timesteps", "eval_freq", "checkpoint_freq", "n_eval_episodes"):
        v = cfg[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < (0 if key.endswith("freq") else 1):
            raise ValueError(f"{source}: {key} must be a whole number >= 1 (freqs: >= 0, 0 = off), got {v!r}")
    if cfg["vec_env"] not in ("dummy", "subproc"):
        raise ValueError(f"{source}: vec_env must be 'dummy' or 'subproc', got {cfg['vec_env']!r}")
    for key in ("env_kwargs", "hyperparams"):
        if not isinstance(cfg[key], dict):
            raise ValueError(f"{source}: {key} must be a mapping, got {cfg[key]!r}")
    if not isinstance(cfg["wrappers"], list) or any(w not in WRAPPERS for w in cfg["wrappers"]):
        raise ValueError(f"{source}: wrappers must be a list of names from {sorted(WRAPPERS)}, got {cfg['wrappers']!r}")
    return cfg


def apply_overrides(cfg: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Apply ``key=value`` overrides; dotted keys reach into mappings (``hyperparams.learning_rate=1e-3``);
    values are parsed as YAML (numbers, booleans, lists)."""
    import yaml

    out = copy.deepcopy(cfg)
    for item in overrides:
        if "=" not in item:
            raise ValueError(f"override {item!r} must look like key=value (e.g. hyperparams.gamma=0.99)")
        key, raw = item.split("=", 1)
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError as exc:
            raise ValueError(f"override {item!r}: value is not valid YAML: {exc}") from exc
        parts = key.split(".")
        if parts[0] not in DEFAULTS:
            raise ValueError(f"override {item!r}: unknown key {parts[0]!r}; expected one of {sorted(DEFAULTS)}")
        node = out
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ValueError(f"override {item!r}: {part!r} is not a mapping")
        node[parts[-1]] = value
    return validate_config(out, source="overrides")


def _rescale_action(env: gym.Env) -> gym.Env:
    from gymnasium.wrappers import RescaleAction

    return RescaleAction(env, -1.0, 1.0)


def _fitness_reward(env: gym.Env) -> gym.Env:
    from vo_gym.wrappers import FitnessReward

    return FitnessReward(env)


def _flatten(env: gym.Env) -> gym.Env:
    from gymnasium.wrappers import FlattenObservation

    return FlattenObservation(env)


WRAPPERS = {"rescale_action": _rescale_action, "fitness_reward": _fitness_reward, "flatten": _flatten}


def make_env(env_id: str, env_kwargs: dict[str, Any] | None = None, wrappers: list[str] | tuple = ()) -> gym.Env:
    """``gym.make`` the env with its wrappers (by name, in order), then a ``Monitor`` for episode stats.

    ``env_id`` may carry its module (``vo_gym:vo_gym/LambdaTuning-v0``) so that spawned workers import
    the package that registers it.
    """
    from stable_baselines3.common.monitor import Monitor

    env = gym.make(env_id, **(env_kwargs or {}))
    for name in wrappers:
        env = WRAPPERS[name](env)
    return Monitor(env)


def _qualified(env_id: str) -> str:
    return env_id if ":" in env_id or not env_id.startswith("vo_gym/") else f"vo_gym:{env_id}"


def make_vec(cfg: dict[str, Any], n_envs: int | None = None, seed: int | None = None, vec_env: str | None = None):
    """The vectorised env of a configuration (``SubprocVecEnv`` with ``vec_env: subproc``)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    n = n_envs or cfg["n_envs"]
    fn = partial(make_env, _qualified(cfg["env_id"]), cfg["env_kwargs"], list(cfg["wrappers"]))
    kind = vec_env or cfg["vec_env"]
    venv = SubprocVecEnv([fn] * n, start_method="spawn") if kind == "subproc" and n > 1 else DummyVecEnv([fn] * n)
    venv.seed(cfg["seed"] if seed is None else seed)
    return venv


def latest_checkpoint(out: str | Path) -> Path | None:
    """The newest ``checkpoints/model_<steps>_steps.zip`` of a run directory, or None."""
    ck = Path(out) / "checkpoints"
    best, best_steps = None, -1
    for p in ck.glob("model_*_steps.zip"):
        m = re.fullmatch(r"model_(\d+)_steps\.zip", p.name)
        if m and int(m.group(1)) > best_steps:
            best, best_steps = p, int(m.group(1))
    return best


def _atomic_write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def versions() -> dict[str, str]:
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
    }


@dataclass
class TrainResult:
    model: Any
    out: Path
    num_timesteps: int
    resumed_from: Path | None


def load_model(path: str | Path, algo: str, env=None, device: str = "cpu"):
    """Load a saved SB3 model of algorithm ``algo``."""
    algos = _algos()
    if algo not in algos:
        raise ValueError(f"algo must be one of {sorted(algos)}, got {algo!r}")
    p = Path(path)
    if not p.is_file() and not p.with_suffix(".zip").is_file():
        raise ValueError(f"model file {str(p)!r} does not exist")
    return algos[algo].load(str(p), env=env, device=device)


def train(
    cfg: dict[str, Any],
    out: str | Path,
    *,
    resume: bool = True,
    command: str | None = None,
    progress_bar: bool = False,
    verbose: int = 0,
) -> TrainResult:
    """Train (or resume) the run of ``cfg`` in directory ``out``; returns the model and its step count."""
    import yaml
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback

    cfg = validate_config({**copy.deepcopy(DEFAULTS), **cfg})
    algos = _algos()
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out must be a directory, got the file {str(out)!r}")
    out.mkdir(parents=True, exist_ok=True)
    ckpt = latest_checkpoint(out) if resume else None
    if ckpt is not None and (out / "config.yml").is_file():
        saved = yaml.safe_load((out / "config.yml").read_text())
        for key in ("algo", "env_id"):
            if saved.get(key) != cfg[key]:
                raise ValueError(
                    f"cannot resume {str(out)!r}: it was trained with {key}={saved.get(key)!r}, "
                    f"the configuration asks for {cfg[key]!r}"
                )
    _atomic_write(out / "config.yml", yaml.safe_dump(cfg, sort_keys=False))
    line = command if command is not None else " ".join(sys.argv)
    with open(out / "command.txt", "a") as fh:
        fh.write(line + "\n")
    _atomic_write(out / "versions.json", json.dumps(versions(), indent=2) + "\n")

    venv = make_vec(cfg)
    eval_env = make_vec(cfg, n_envs=1, seed=cfg["eval_seed"], vec_env="dummy")
    algo_cls = algos[cfg["algo"]]
    if ckpt is not None:
        model = algo_cls.load(str(ckpt), env=venv, device=cfg["device"])
        buf = ckpt.with_name(ckpt.name.replace("model_", "model_replay_buffer_").replace(".zip", ".pkl"))
        if cfg["algo"] in OFF_POLICY and buf.is_file():
            model.load_replay_buffer(str(buf))
        model.set_logger(_logger(out))
    else:
        model = algo_cls(
            cfg["policy"], venv, seed=cfg["seed"], verbose=verbose, device=cfg["device"],
            tensorboard_log=str(out / "tb"), **cfg["hyperparams"],
        )
    callbacks = []
    n = venv.num_envs
    if cfg["checkpoint_freq"]:
        callbacks.append(
            CheckpointCallback(
                save_freq=max(1, cfg["checkpoint_freq"] // n), save_path=str(out / "checkpoints"),
                name_prefix="model", save_replay_buffer=cfg["algo"] in OFF_POLICY,
            )
        )
    if cfg["eval_freq"]:
        callbacks.append(
            EvalCallback(
                eval_env, n_eval_episodes=cfg["n_eval_episodes"], eval_freq=max(1, cfg["eval_freq"] // n),
                log_path=str(out / "eval"), best_model_save_path=str(out / "eval"), deterministic=True,
                verbose=0,
            )
        )
    remaining = cfg["total_timesteps"] - int(model.num_timesteps)
    if remaining > 0:
        model.learn(
            total_timesteps=remaining, callback=CallbackList(callbacks), reset_num_timesteps=ckpt is None,
            tb_log_name=cfg["algo"], progress_bar=progress_bar,
        )
    tmp = out / ".model.tmp.zip"
    model.save(str(tmp))
    os.replace(tmp, out / "model.zip")
    # a last checkpoint at the final step count, so a later resume with a larger budget continues here
    if cfg["checkpoint_freq"]:
        model.save(str(out / "checkpoints" / f"model_{model.num_timesteps}_steps.zip"))
        if cfg["algo"] in OFF_POLICY:
            model.save_replay_buffer(str(out / "checkpoints" / f"model_replay_buffer_{model.num_timesteps}_steps.pkl"))
    venv.close()
    eval_env.close()
    return TrainResult(model=model, out=out, num_timesteps=int(model.num_timesteps), resumed_from=ckpt)


def _logger(out: Path):
    from stable_baselines3.common.logger import configure

    return configure(str(out / "tb" / "resumed"), ["tensorboard"])
