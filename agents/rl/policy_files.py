"""Saving and loading trained policies without running hidden code.

stable-baselines3 saves a model as a zip whose ``data`` entry holds pickled objects (its spaces,
schedules, ...); replay buffers and ``VecNormalize`` statistics are pickles too. Unpickling runs
whatever code the file names, so a crafted ``model.zip`` runs it the moment it is loaded. vo-gym
therefore loads policies from two files that hold only data:

- ``policy.safetensors``: the policy's weights (the tensors of ``policy.state_dict()``, in the
  safetensors format, which cannot hold code), with metadata: the format, the algorithm, the policy
  class name, the step count and the observation and action spaces (as JSON);
- ``config.yml``: the run's configuration (read with ``yaml.safe_load``), whose ``hyperparams`` rebuild
  the policy's architecture (``policy_kwargs``).

:func:`load_policy` builds the algorithm from the configuration on a stand-in env that has the
recorded spaces (nothing is stepped), then loads the weights with ``load_state_dict``: the same
network, without unpickling anything. A run directory of ``vo-gym train`` holds ``policy.safetensors``
beside ``model.zip`` (and ``checkpoints/policy_<steps>_steps.safetensors``, ``eval/best_policy.safetensors``).

Loading the SB3 zips themselves (``load_model``, or :func:`load_run` with ``trust_pickle=True``) is
for the user's own runs only, e.g. to resume training or to export an older run with
:func:`export_policy`.
"""

from __future__ import annotations

import copy
import json
import math
import re
import warnings
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from vo_gym.agents.rl.config import DEFAULTS, algo_class, read_yaml, sb3_kwargs, validate_config
from vo_gym.agents.rl.schema import MAX_SPACE_SIZE, check_model_memory
from vo_gym.core import datafiles
from vo_gym.core.config import shown
from vo_gym.core.extras import require
from vo_gym.core.io import save_atomic

__all__ = [
    "POLICY_FILE",
    "FORMAT",
    "PickleRefused",
    "save_policy",
    "load_policy",
    "load_model",
    "load_run",
    "export_policy",
    "space_to_json",
    "space_from_json",
    "policy_checkpoints",
    "latest_checkpoint",
    "policy_steps",
]

POLICY_FILE = "policy.safetensors"
FORMAT = "vo-gym-policy-1"
_PICKLE_HINT = (
    "SB3 zips unpickle their contents, which can run code hidden in the file; pass --trust-pickle "
    "(trust_pickle=True) only for a run of your own"
)


class PickleRefused(ValueError):
    """Loading would unpickle a file (an SB3 ``.zip``, a replay buffer, ``VecNormalize`` statistics)
    and the caller did not say that it trusts it."""


# -- spaces as JSON ---------------------------------------------------------------------------------


def _floats(a: np.ndarray) -> list[Any]:
    return [
        x if np.isfinite(x) else ("inf" if x > 0 else "-inf")
        for x in np.asarray(a, np.float64).ravel().tolist()
    ]


def space_to_json(space: gym.Space) -> dict[str, Any]:
    """A ``Box`` or ``Discrete`` space as a JSON-able mapping (infinite bounds as ``"inf"``)."""
    if isinstance(space, gym.spaces.Box):
        return {
            "type": "Box",
            "shape": list(space.shape),
            "dtype": str(space.dtype),
            "low": _floats(space.low),
            "high": _floats(space.high),
        }
    if isinstance(space, gym.spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start)}
    raise ValueError(f"only Box and Discrete spaces can be saved with a policy, got {space!r}")


def _whole(value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ValueError(f"expected a whole number in [{low}, {high}], got {shown(value)}")
    return value


def space_from_json(data: Any, what: str = "space") -> gym.Space:
    """The space of :func:`space_to_json`; raises ``ValueError`` for anything else, and for a space of more
    than :data:`vo_gym.agents.rl.schema.MAX_SPACE_SIZE` entries (checked before it is built)."""
    cap = MAX_SPACE_SIZE
    try:
        kind = data["type"]
        if kind == "Box":
            shape = tuple(_whole(n, 0, cap) for n in data["shape"])
            if len(shape) > 8 or math.prod(shape) > cap:
                raise ValueError(f"a shape of {shown(list(shape))}, more than {cap} entries (MAX_SPACE_SIZE)")
            dtype = np.dtype(str(data["dtype"]))
            if dtype.kind != "f":
                raise ValueError(f"dtype {dtype}")
            bounds = []
            for key in ("low", "high"):
                values = data[key]
                if not isinstance(values, list) or len(values) != math.prod(shape):
                    raise ValueError(f"{key} must list {math.prod(shape)} numbers")
                bounds.append(np.array([float(x) for x in values], dtype=np.float64).reshape(shape))
            low, high = bounds
            if np.isnan(low).any() or np.isnan(high).any() or not (low <= high).all():
                raise ValueError("low and high must be numbers with low <= high")
            return gym.spaces.Box(low.astype(dtype), high.astype(dtype), shape=shape, dtype=dtype)
        if kind == "Discrete":
            n = _whole(data["n"], 1, cap)
            start = _whole(data.get("start", 0), -(2**62), 2**62)
            return gym.spaces.Discrete(n, start=start)
        raise ValueError(f"type {shown(kind)}")
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise ValueError(
            f"{what}: expected a Box or Discrete space as vo-gym saves it (at most {cap} entries, "
            f"vo_gym.agents.rl.schema.MAX_SPACE_SIZE), got {shown(data)} ({' '.join(str(exc).split())})"
        ) from None


# -- saving -----------------------------------------------------------------------------------------


def save_policy(model: Any, path: str | Path, algo: str) -> Path:
    """Write the weights of ``model.policy`` and its spaces to ``path`` (safetensors), atomically."""
    st = require("safetensors.torch", "rl", "saving policies", package="safetensors")
    policy = model.policy
    tensors = {k: v.detach().cpu().contiguous().clone() for k, v in policy.state_dict().items()}
    meta = {
        "format": FORMAT,
        "algo": str(algo),
        "policy_class": type(policy).__name__,
        "num_timesteps": str(int(model.num_timesteps)),
        "observation_space": json.dumps(space_to_json(policy.observation_space)),
        "action_space": json.dumps(space_to_json(policy.action_space)),
    }
    return save_atomic(path, lambda tmp: st.save_file(tensors, tmp, metadata=meta))


# -- loading ----------------------------------------------------------------------------------------


class _Spaces(gym.Env):
    """An env that only has spaces: what an SB3 algorithm needs to build its policy."""

    def __init__(self, observation_space: gym.Space, action_space: gym.Space) -> None:
        self.observation_space = observation_space
        self.action_space = action_space

    def reset(self, *, seed: int | None = None, options: dict | None = None):  # pragma: no cover
        raise RuntimeError("a policy loaded with load_policy has no env: pass one to act in")

    def step(self, action: Any):  # pragma: no cover
        raise RuntimeError("a policy loaded with load_policy has no env: pass one to act in")


def load_policy(path: str | Path, config: dict[str, Any]) -> Any:
    """The SB3 model of run ``config`` with the weights of ``path`` (a file of :func:`save_policy`).

    Nothing is unpickled: the algorithm is built from ``config`` (its ``algo``, ``policy``,
    ``hyperparams``) on an env that has the spaces recorded in the file, and the weights are loaded
    with ``load_state_dict(strict=True)``. ``model.num_timesteps`` is the recorded step count. The
    model predicts (``model.predict``, ``model.policy``); to train it further, ``model.set_env(env)``.
    """
    st = require("safetensors", "rl", "loading policies", package="safetensors")
    from safetensors.torch import load_file

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"policy file {str(path)!r} does not exist")
    cfg = validate_config({**copy.deepcopy(DEFAULTS), **copy.deepcopy(dict(config))}, source=str(path))
    algo_cls = algo_class(cfg["algo"])  # stable-baselines3 is needed: say so before reading anything
    try:
        with st.safe_open(str(path), framework="pt") as fh:
            meta = fh.metadata() or {}
        tensors = load_file(str(path))
    except Exception as exc:  # safetensors raises its own error types for a damaged file
        raise ValueError(f"policy file {str(path)!r} is not a readable safetensors file: {exc}") from None
    if meta.get("format") != FORMAT:
        raise ValueError(f"policy file {str(path)!r}: format {meta.get('format')!r}, expected {FORMAT!r}")
    if meta.get("algo") != cfg["algo"]:
        raise ValueError(
            f"policy file {str(path)!r} holds a {meta.get('algo')!r} policy, its config says "
            f"algo={cfg['algo']!r}"
        )
    try:
        spaces = [
            space_from_json(datafiles.parse(meta[key], "json", f"{key} of the metadata"), key)
            for key in ("observation_space", "action_space")
        ]
        obs_space, act_space = spaces
        steps = int(meta.get("num_timesteps", "0"))
        if not 0 <= steps < 2**63:
            raise ValueError(f"num_timesteps must be >= 0, got {shown(steps)}")
    except (KeyError, ValueError) as exc:
        raise ValueError(f"policy file {str(path)!r}: bad metadata ({' '.join(str(exc).split())})") from None
    # the networks for these spaces, before they are built (no buffer: acting needs none)
    check_model_memory(cfg, obs_space, act_space, 1, buffers=False, source=f"policy file {str(path)!r}")
    kwargs = sb3_kwargs(algo_cls, cfg["algo"], cfg["hyperparams"])
    if cfg["algo"] in ("sac", "td3", "ddpg"):
        kwargs["buffer_size"] = 1  # no replay buffer is needed to act
    from stable_baselines3.common.vec_env import DummyVecEnv

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # batch-size hints of on-policy algorithms on one stand-in env
        model = algo_cls(
            cfg["policy"],
            DummyVecEnv([lambda: _Spaces(obs_space, act_space)]),
            device=cfg["device"],
            **kwargs,
        )
    try:
        model.policy.load_state_dict(tensors, strict=True)
    except RuntimeError as exc:
        first = str(exc).strip().splitlines()
        raise ValueError(
            f"policy file {str(path)!r} does not fit the policy its config.yml builds: "
            f"{first[0] if first else exc}"
        ) from None
    model.policy.set_training_mode(False)
    model.num_timesteps = steps
    return model


def load_model(
    path: str | Path, algo: str, env: Any = None, device: str = "cpu", *, trust_pickle: bool = False
):
    """Load an SB3 model zip of algorithm ``algo``: this UNPICKLES the file, so it runs any code in it.

    Refused (:class:`PickleRefused`) unless ``trust_pickle``: for the user's own runs only.
    """
    p = Path(path)
    if not p.is_file() and not p.with_suffix(".zip").is_file():
        raise ValueError(f"model file {str(p)!r} does not exist")
    if not trust_pickle:
        raise PickleRefused(f"refusing to load {str(p)!r}: {_PICKLE_HINT}")
    return algo_class(algo).load(str(p), env=env, device=device)


def _steps_files(run: str | Path, prefix: str, suffix: str) -> list[tuple[int, Path]]:
    """``(steps, path)`` of the run's ``checkpoints/<prefix>_<steps>_steps<suffix>``, newest first."""
    pattern = re.compile(rf"{re.escape(prefix)}_(\d+)_steps{re.escape(suffix)}")
    found = []
    for p in (Path(run) / "checkpoints").glob(f"{prefix}_*_steps{suffix}"):
        m = pattern.fullmatch(p.name)
        if m:
            found.append((int(m.group(1)), p))
    return sorted(found, reverse=True)


def policy_checkpoints(run: str | Path) -> list[tuple[int, Path]]:
    """The ``checkpoints/policy_<steps>_steps.safetensors`` of a run, newest first."""
    return _steps_files(run, "policy", ".safetensors")


def latest_checkpoint(out: str | Path) -> Path | None:
    """The newest complete ``checkpoints/model_<steps>_steps.zip`` of a run directory, or None.

    A checkpoint cut short (not a readable zip archive, e.g. when the process was killed while
    writing it) is skipped with a warning.
    """
    for _, p in _steps_files(out, "model", ".zip"):
        try:
            with zipfile.ZipFile(p) as zf:
                if "data" in zf.namelist():
                    return p
        except (zipfile.BadZipFile, OSError):
            pass
        warnings.warn(f"skipping the incomplete checkpoint {str(p)!r}", stacklevel=2)
    return None


def policy_steps(path: Path) -> int | None:
    """The step count recorded in a ``policy.safetensors`` (None if there is no readable file)."""
    try:
        from safetensors import safe_open  # the rl extra

        with safe_open(str(path), framework="pt") as fh:
            return int((fh.metadata() or {}).get("num_timesteps", "0"))
    except Exception:  # a missing or damaged file: the run is not complete
        return None


def _run_config(run_dir: Path, run: Any) -> dict[str, Any]:
    cfg_path = run_dir / "config.yml"
    if not cfg_path.is_file():
        raise ValueError(
            f"run {str(run)!r}: no config.yml in {str(run_dir)!r}; expected a run directory of vo-gym train"
        )
    data = read_yaml(cfg_path, "config")
    return validate_config({**copy.deepcopy(DEFAULTS), **data}, source=str(cfg_path))


def load_run(
    run: str | Path, which: str = "final", *, trust_pickle: bool = False
) -> tuple[Any, dict[str, Any]]:
    """The model and the configuration of a run directory (or of a policy file inside one).

    ``which``: ``final`` (``policy.safetensors``), ``best`` (``eval/best_policy.safetensors``) or
    ``latest`` (the newest ``checkpoints/policy_<steps>_steps.safetensors``), loaded with
    :func:`load_policy`: no pickle is read. A run that has only SB3 zips (``model.zip``, ...) is
    refused with :class:`PickleRefused` unless ``trust_pickle`` (then the zip is loaded with SB3).
    A path to a ``.safetensors`` or ``.zip`` file loads that file with its run's ``config.yml``.
    """
    if which not in ("final", "best", "latest"):
        raise ValueError(f"which must be 'final', 'best' or 'latest', got {which!r}")
    p = Path(run)
    if p.is_file() or p.suffix in (".zip", ".safetensors"):
        run_dir = p.parent if (p.parent / "config.yml").is_file() else p.parent.parent
        safe, zipped = (p, None) if p.suffix == ".safetensors" else (None, p)
    else:
        run_dir = p
        if which == "final":
            safe, zipped = p / POLICY_FILE, p / "model.zip"
        elif which == "best":
            safe, zipped = p / "eval" / "best_policy.safetensors", p / "eval" / "best_model.zip"
        else:
            found = policy_checkpoints(p)
            safe = found[0][1] if found else None
            zipped = latest_checkpoint(p)
    # what was looked for, in the messages below (a checkpoint has no one name until one is found)
    if safe is not None:
        wanted, missing = safe.name, f"no policy file {str(safe)!r}"
    elif run_dir is p:  # --which latest, and no checkpoint
        wanted = "checkpoints/policy_<steps>_steps.safetensors"
        missing = f"no checkpoint {wanted} in {str(p / 'checkpoints')!r}"
    else:
        wanted, missing = POLICY_FILE, f"no policy file {str(p)!r}"
    cfg = _run_config(run_dir, run)
    if safe is not None and safe.is_file():
        return load_policy(safe, cfg), cfg
    if zipped is not None and zipped.is_file():
        if not trust_pickle:
            raise PickleRefused(
                f"run {str(run)!r} has no {wanted} but only "
                f"{str(zipped)!r}; {_PICKLE_HINT} (export_policy then writes the safe file)"
            )
        return load_model(zipped, cfg["algo"], device=cfg["device"], trust_pickle=True), cfg
    raise ValueError(f"run {str(run)!r}: {missing}")


def export_policy(run: str | Path, *, trust_pickle: bool = False) -> Path:
    """Write ``policy.safetensors`` for a run that has only its SB3 ``model.zip`` (an older run).

    Loading the zip unpickles it: ``trust_pickle=True`` says the run is the user's own.
    """
    run = Path(run)
    cfg = _run_config(run, run)
    model = load_model(run / "model.zip", cfg["algo"], device=cfg["device"], trust_pickle=trust_pickle)
    return save_policy(model, run / POLICY_FILE, cfg["algo"])
