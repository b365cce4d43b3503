"""Training stable-baselines3 agents on the vo-gym envs (the ``rl`` extra).

:func:`train` trains (or resumes) the run of a configuration (:mod:`vo_gym.agents.rl.config`) in a run
directory, which holds::

    config.yml          the resolved configuration (rewritten at every start or resume)
    command.txt         the command lines that started and resumed the run, one per line
    versions.json       Python, vo-gym, SB3, torch, gymnasium, numpy versions
    summary.json        steps, wall time and steps per second of each session (appended per session)
    policy.safetensors  the final policy's weights and spaces (what ``vo-gym evaluate`` loads, no pickle)
    model.zip           the final SB3 model (a pickle: for the user's own resumes and SB3 tools)
    checkpoints/        model_<steps>_steps.zip, policy_<steps>_steps.safetensors (and the replay buffer
                        of off-policy algorithms, the reward statistics of normalize_reward)
    eval/               best_model.zip, best_policy.safetensors and evaluations.npz of the evaluation callback
    tb/                 TensorBoard logs (one run per algorithm; a resumed run continues its curve)

``train(config, out, resume=True, trust_pickle=True)`` resumes from the newest complete checkpoint
when the directory has one, continuing the step count (``reset_num_timesteps=False``), the TensorBoard
curve and the evaluation history. Resuming loads SB3's pickles (the model zip, the replay buffer, the
reward statistics), which run any code they hold: it is refused unless ``trust_pickle`` (the CLI's
``--trust-pickle``) says the run is the user's own. An interrupted session (Ctrl-C) saves a checkpoint
at the step it reached.

Every env gets ``info["is_success"] = info["reached"]`` on its last step
(:class:`vo_gym.sim.wrappers.SuccessInfo`, so that the evaluation callback logs a success rate) and a
``Monitor``.
"""

from __future__ import annotations

import copy
import inspect
import json
import os
import platform
import shlex
import sys
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import vo_gym
from vo_gym.agents.rl.config import (
    ACTION_WRAPPERS,
    DEFAULTS,
    OFF_POLICY,
    SAFE_ON_RESUME,
    VECTOR_WRAPPERS,
    algo_class,
    apply_overrides,
    apply_wrappers,
    config_names,
    hyperparams_file,
    load_config,
    read_yaml,
    sb3_kwargs,
    validate_config,
    wrapper_spec,
)
from vo_gym.agents.rl.policy_files import POLICY_FILE, PickleRefused, latest_checkpoint, save_policy
from vo_gym.agents.rl.schema import check_model_memory
from vo_gym.agents.rl.vec_env import native_vec_env
from vo_gym.core.extras import require
from vo_gym.core.io import check_new_files, check_out, save_atomic, write_text_atomic
from vo_gym.sim.wrappers import SuccessInfo

__all__ = [
    "make_env",
    "make_vec",
    "native_vec",
    "train",
    "TrainResult",
    "versions",
    "command_line",
    "train_from_options",
    "default_run_dir",
    "resolve_run",
]


def _sb3() -> Any:
    return require("stable_baselines3", "rl", "training", package="stable-baselines3")


def make_env(
    env_id: str,
    env_kwargs: Mapping[str, Any] | None = None,
    wrappers: Sequence[Any] = (),
) -> gym.Env:
    """``gym.make`` the env, apply its wrappers (in order), then :class:`SuccessInfo` and a ``Monitor``.

    ``env_id`` may carry its module (``vo_gym:vo_gym/LambdaTuning-v0``) so that spawned workers import
    the package that registers it.
    """
    _sb3()
    from stable_baselines3.common.monitor import Monitor

    try:
        env = gym.make(env_id, **dict(env_kwargs or {}))
    except TypeError as exc:
        raise ValueError(f"env_kwargs {dict(env_kwargs or {})!r} do not fit {env_id!r}: {exc}") from exc
    env = apply_wrappers(env, wrappers)
    return Monitor(SuccessInfo(env), info_keywords=())


def _qualified(env_id: str) -> str:
    return env_id if ":" in env_id or not env_id.startswith("vo_gym/") else f"vo_gym:{env_id}"


def make_vec(
    cfg: Mapping[str, Any], n_envs: int | None = None, seed: int | None = None, vec_env: str | None = None
):
    """The vectorised env of a configuration (``SubprocVecEnv`` with ``vec_env: subproc`` and more than
    one env; spawned workers; ``native``: :func:`native_vec`). Env ``k`` is seeded ``seed + k`` at its
    first reset."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    n = int(n_envs or cfg["n_envs"])
    kind = vec_env or cfg["vec_env"]
    if kind == "native":
        return native_vec(cfg, n, int(cfg["seed"] if seed is None else seed))
    fn = partial(make_env, _qualified(cfg["env_id"]), dict(cfg["env_kwargs"]), list(cfg["wrappers"]))
    if kind == "subproc" and n > 1:
        fn().close()  # fail here, with the env's own message, rather than in a worker
        venv = SubprocVecEnv([fn] * n, start_method="spawn")
    else:
        venv = DummyVecEnv([fn] * n)
    venv.seed(int(cfg["seed"] if seed is None else seed))
    return venv


def native_vec(cfg: Mapping[str, Any], n_envs: int, seed: int):
    """The native vector env of the configuration's env (:func:`vo_gym.agents.rl.vec_env.native_vec_env`: the
    ``vector_entry_point`` of ``VirtualObstacle-v0`` or ``LambdaTuning-v0``) with the configuration's
    wrappers, as an SB3 ``VecEnv`` with a ``VecMonitor``. An env without a native vector env is refused
    in one line naming ``vec_env``.

    The wrappers are the gymnasium vector versions of the configuration's (:data:`VECTOR_WRAPPERS`),
    applied in its order under the one SB3 adapter: the same rewards, actions and observations per
    sub-env as the single-env wrappers in a ``DummyVecEnv`` (tested). ``flatten`` has no vector
    version, and the list may hold one action wrapper at most (``rescale_action``,
    ``residual_lambda`` or ``discrete_lambda``)."""
    from stable_baselines3.common.vec_env import VecMonitor  # the rl extra

    specs = [wrapper_spec(w) for w in cfg["wrappers"]]
    actions = [name for name, _ in specs if name in ACTION_WRAPPERS]
    if len(actions) > 1:
        raise ValueError(f"vec_env: native takes at most one action wrapper, got {actions}")
    bad = [name for name, _ in specs if name not in VECTOR_WRAPPERS]
    if bad:
        raise ValueError(
            f"vec_env: native has no vector version of the wrapper(s) {bad}; use vec_env: dummy or subproc"
        )
    env_id = cfg["env_id"].split(":")[-1]
    venv = native_vec_env(
        int(n_envs), dict(cfg["env_kwargs"]), list(cfg["wrappers"]), seed=int(seed), env_id=env_id
    )
    return VecMonitor(venv)


# -- checkpoints ------------------------------------------------------------------------------------


def _replay_buffer_of(ckpt: Path) -> Path:
    return ckpt.with_name(ckpt.name.replace("model_", "model_replay_buffer_").replace(".zip", ".pkl"))


def _vecnormalize_of(ckpt: Path) -> Path:
    return ckpt.with_name(ckpt.name.replace("model_", "model_vecnormalize_").replace(".zip", ".pkl"))


def _policy_of(ckpt: Path) -> Path:
    return ckpt.with_name(ckpt.name.replace("model_", "policy_").replace(".zip", ".safetensors"))


def _save_model(model: Any, path: Path) -> None:
    """``model.save`` through the atomic writer (a reader never sees half a zip, an interrupted save
    leaves no temporary file)."""
    save_atomic(path, model.save, suffix=".zip")


def _save_checkpoint(model: Any, out: Path, algo: str) -> Path:
    path = out / "checkpoints" / f"model_{model.num_timesteps}_steps.zip"
    # the buffer and the reward statistics first: a complete model zip implies complete companions
    if algo in OFF_POLICY:
        save_atomic(_replay_buffer_of(path), model.save_replay_buffer, suffix=".pkl")
    norm = model.get_vec_normalize_env()
    if norm is not None:
        save_atomic(_vecnormalize_of(path), norm.save, suffix=".pkl")
    save_policy(model, _policy_of(path), algo)
    _save_model(model, path)
    return path


#: What :func:`train` writes into its run directory (files and folders).
RUN_FILES = ("config.yml", "command.txt", "versions.json", "summary.json", POLICY_FILE, "model.zip")
RUN_FOLDERS = ("checkpoints", "eval", "tb")


def is_run_dir(out: Path) -> bool:
    """Whether ``out`` holds a run of :func:`train`: its ``config.yml`` and the ``versions.json`` that
    train writes beside it (with the vo-gym and SB3 versions). Such a directory is train's own: it
    resumes it, or moves its results aside (``resume=False``)."""
    try:
        v = json.loads((out / "versions.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return False
    return (
        isinstance(v, dict) and {"vo_gym", "stable_baselines3"} <= set(v) and (out / "config.yml").is_file()
    )


def claim_run_dir(out: Path, *, overwrite: bool = False) -> None:
    """Refuse a run directory that holds files of train's names but is not a run of train's
    (:func:`is_run_dir`), unless ``overwrite``; remove the temporary files that a killed run left."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"out must be a directory, got the file {str(out)!r}")
    if not out.is_dir():
        return
    if not is_run_dir(out):
        folders = [out / d for d in RUN_FOLDERS if (out / d).is_dir() and any((out / d).iterdir())]
        check_new_files([*(out / f for f in RUN_FILES), *folders[:1]], overwrite=overwrite, folders=True)
        return
    for d in (out, out / "checkpoints", out / "eval"):  # a SIGKILL's leftovers: no process unwinds those
        if d.is_dir():
            for tmp in [*d.glob(".*.tmp"), *d.glob(".*.tmp.*")]:
                tmp.unlink(missing_ok=True)


def versions() -> dict[str, str]:
    """The versions of the software a model was trained with."""
    import stable_baselines3
    import torch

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


def _callbacks(
    cfg: Mapping[str, Any], out: Path, eval_env: Any, n_envs: int, resume: bool, progress: bool = False
):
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
                best = self.best_mean_reward
                ok = super()._on_step()
                if self.best_mean_reward > best:  # a new best: saved here, through the atomic writer
                    _save_model(self.model, out / "eval" / "best_model.zip")
                    save_policy(self.model, out / "eval" / "best_policy.safetensors", cfg["algo"])
                return ok
            return super()._on_step()

    class _Progress(BaseCallback):
        """A progress bar on stderr: steps of the budget, steps per second and the latest evaluation."""

        def __init__(self, evaluation: Any) -> None:
            super().__init__()
            self.evaluation = evaluation
            self.bar: Any = None
            self.seen = 0

        def _on_training_start(self) -> None:
            from tqdm.auto import tqdm

            self.bar = tqdm(
                total=int(cfg["total_timesteps"]),
                initial=int(self.model.num_timesteps),
                desc=f"train {cfg['algo']}",
                unit="step",
                unit_scale=int(cfg["total_timesteps"]) >= 100_000,  # 1.50M/2.50M, but 128/256
                file=sys.stderr,
                dynamic_ncols=True,
            )

        def _on_step(self) -> bool:
            self.bar.update(int(self.model.num_timesteps) - self.bar.n)
            ev = self.evaluation
            if ev is not None and len(ev.evaluations_results) != self.seen:
                self.seen = len(ev.evaluations_results)
                post = {"eval reward": f"{ev.last_mean_reward:.3g}"}
                if ev.evaluations_successes:
                    post["success"] = f"{np.mean(ev.evaluations_successes[-1]):.0%}"
                self.bar.set_postfix(post, refresh=False)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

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

    callbacks: list[Any] = [_EpisodeInfo()]
    if cfg["checkpoint_freq"]:
        callbacks.append(_Checkpoints(save_freq=max(1, cfg["checkpoint_freq"] // n_envs), save_path=str(out)))
    evaluation = None
    if cfg["eval_freq"]:
        evaluation = _Eval(
            eval_env,
            n_eval_episodes=cfg["n_eval_episodes"],
            eval_freq=max(1, cfg["eval_freq"] // n_envs),
            log_path=str(out / "eval"),
            best_model_save_path=None,  # best_model.zip is saved by _Eval, atomically
            deterministic=True,
            verbose=0,
        )
        callbacks.append(evaluation)
    if progress:
        callbacks.append(_Progress(evaluation))
    return callbacks


# -- training ---------------------------------------------------------------------------------------


def command_line(subcommand: str, args: Any) -> str:
    """The ``vo-gym`` command equivalent to parsed ``args`` (every option spelled out), for command.txt.

    Built from the parsed namespace rather than ``sys.argv``, so that it is right however the command
    was started (``vo-gym``, ``python -m vo_gym.app.cli``, ``vo_gym.app.cli.main([...])``).
    """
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
        config: the resolved configuration.
    """

    model: Any
    out: Path
    num_timesteps: int
    resumed_from: Path | None
    session_steps: int = 0
    wall_time: float = 0.0
    config: dict[str, Any] | None = None

    @property
    def model_path(self) -> Path:
        return self.out / "model.zip"

    @property
    def policy_path(self) -> Path:
        """The final policy's weights (``policy.safetensors``), what ``vo-gym evaluate`` loads."""
        return self.out / POLICY_FILE

    def describe(self) -> str:
        """One line: what was trained, how many steps, from where, how fast, where the policy is."""
        cfg = self.config or {}
        src = f" (resumed from {self.resumed_from})" if self.resumed_from else ""
        rate = (
            f", {self.session_steps / self.wall_time:.0f} steps/s"
            if self.wall_time > 0 and self.session_steps
            else ""
        )
        return (
            f"trained {cfg.get('algo')} on {cfg.get('env_id')}: {self.num_timesteps} steps{src}{rate}; "
            f"policy {self.policy_path}, model {self.model_path}"
        )


def train(
    cfg: Mapping[str, Any],
    out: str | Path,
    *,
    resume: bool = True,
    trust_pickle: bool = False,
    command: str | None = None,
    progress_bar: bool = False,
    verbose: int = 0,
    overwrite: bool = False,
) -> TrainResult:
    """Train (or resume) the run of ``cfg`` in directory ``out``; returns the model and its step count.

    With ``resume`` and a checkpoint in ``out``, training continues (only with ``trust_pickle``: the
    checkpoint is an SB3 pickle, see the module's docstring) from the newest checkpoint up to
    ``total_timesteps`` in all (a budget already reached trains no further). The configuration must
    then agree with the saved one on ``algo, env_id, env_kwargs, wrappers, policy, hyperparams``.
    Without ``resume``, a new run starts at step 0; an earlier run's ``checkpoints/``, ``eval/``,
    ``model.zip`` and ``summary.json`` in ``out`` are renamed ``<name>.replaced-<time>`` (kept, out
    of the way of later resumes).

    ``out`` is train's own when it is new, empty, or a run of train (:func:`is_run_dir`); a directory
    holding files of train's names that is not a run is refused unless ``overwrite``. Every file is
    written atomically (:func:`vo_gym.core.io.save_atomic` for SB3's zips and pickles), so that no
    temporary file outlives an interrupted save. ``progress_bar``: a bar on stderr with the steps, the
    steps per second and the latest evaluation's mean reward and success rate.
    """
    out = check_out(out)
    yaml = require("yaml", "rl", "training", package="pyyaml")
    cfg = validate_config({**copy.deepcopy(DEFAULTS), **copy.deepcopy(dict(cfg))})
    algo_cls = algo_class(cfg["algo"])
    kwargs = sb3_kwargs(algo_cls, cfg["algo"], cfg["hyperparams"])  # fail before writing anything
    if out.exists() and not out.is_dir():
        raise ValueError(f"out must be a directory, got the file {str(out)!r}")
    # the networks and the buffer for the env's spaces (one env tells them), before anything is written
    # and before SB3 allocates them
    probe = make_vec(cfg, n_envs=1, vec_env="native" if cfg["vec_env"] == "native" else "dummy")
    try:
        check_model_memory(cfg, probe.observation_space, probe.action_space, cfg["n_envs"])
    finally:
        probe.close()
    claim_run_dir(out, overwrite=overwrite)
    out.mkdir(parents=True, exist_ok=True)
    ckpt = latest_checkpoint(out) if resume else None
    if ckpt is not None and not trust_pickle:
        raise PickleRefused(
            f"{str(out)!r} has the checkpoint {ckpt.name}: resuming unpickles it (and its replay buffer "
            "and reward statistics), which can run code hidden in the files; pass --trust-pickle "
            "(trust_pickle=True) if the run is your own, or --no-resume / another --out to start afresh"
        )
    if ckpt is not None and (out / "config.yml").is_file():
        saved = read_yaml(out / "config.yml", "config")
        for key in SAFE_ON_RESUME:
            if saved.get(key, DEFAULTS[key]) != cfg[key]:
                raise ValueError(
                    f"cannot resume {str(out)!r}: it was trained with {key}={saved.get(key)!r}, the "
                    f"configuration asks for {cfg[key]!r} (use another --out, or --no-resume)"
                )
    if not resume:
        # a fresh run must not later resume from an old one's steps: its results are moved aside, not lost
        stamp = time.strftime("%Y%m%d-%H%M%S")
        for name in ("checkpoints", "eval", "model.zip", POLICY_FILE, "summary.json"):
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
    kwargs = sb3_kwargs(algo_cls, cfg["algo"], cfg["hyperparams"], venv.action_space)  # the noise's shape
    # the evaluation env is wrapped as the training env (SB3 syncs VecNormalize through the same layers)
    eval_kind = "native" if cfg["vec_env"] == "native" else "dummy"
    eval_env = make_vec(cfg, n_envs=1, seed=cfg["eval_seed"], vec_env=eval_kind) if cfg["eval_freq"] else None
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
        callbacks = _callbacks(
            cfg, out, eval_env, venv.num_envs, resume=ckpt is not None, progress=progress_bar
        )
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
                    )
                except KeyboardInterrupt:
                    interrupted = True
        wall = time.perf_counter() - t0
        # a checkpoint at the step count reached, so that a resume (or a larger budget) continues here
        if cfg["checkpoint_freq"] or interrupted:
            _save_checkpoint(model, out, cfg["algo"])
        if not interrupted:
            save_policy(model, out / POLICY_FILE, cfg["algo"])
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
        config=cfg,
    )


def default_run_dir(cfg: Mapping[str, Any], config: str | Path | None = None) -> Path:
    """The run directory of ``vo-gym train`` without ``--out``: ``runs/<NAME>/<algo>-seed<seed>``, where
    ``NAME`` is the configuration's (``--config VirtualObstacle-v0-moving`` or ``--config my-run.yml``:
    ``VirtualObstacle-v0-moving``, ``my-run``), or without ``--config`` the env's (``VirtualObstacle-v0``).
    Each configuration has its own folder: two configurations of one env never share a run."""
    if config:
        name = Path(str(config).split(":")[-1]).name
        for suffix in (".yml", ".yaml"):
            if name.lower().endswith(suffix):
                name = name[: -len(suffix)]
    else:
        name = str(cfg["env_id"]).split(":")[-1].split("/")[-1]
    if not name or name in (".", ".."):
        raise ValueError(f"--config {str(config)!r} names no configuration to name its run folder after")
    return Path("runs") / name / f"{cfg['algo']}-seed{cfg['seed']}"


def resolve_run(
    *,
    env: str = "vo_gym/LambdaTuning-v0",
    config: str | Path | None = None,
    algo: str | None = None,
    timesteps: int | None = None,
    n_envs: int | None = None,
    seed: int | None = None,
    overrides: Sequence[str] = (),
    out: str | Path | None = None,
) -> tuple[dict[str, Any], Path]:
    """The configuration and the run directory of :func:`train_from_options`'s arguments, as it would
    train them (nothing is written)."""
    if not config:
        try:
            hyperparams_file(env)
        except ValueError:
            raise ValueError(
                f"--env {str(env)!r}: vo-gym ships no training configuration for this env (it ships "
                f"{', '.join(config_names())}); to train on another env, write a configuration with its "
                "env_id and pass --config FILE.yml"
            ) from None
    cfg = load_config(config or env)
    if config and env != "vo_gym/LambdaTuning-v0" and cfg["env_id"] != env:
        raise ValueError(f"--env {env!r} disagrees with env_id {cfg['env_id']!r} of --config {str(config)!r}")
    items = list(overrides)
    for key, value in (("algo", algo), ("total_timesteps", timesteps), ("n_envs", n_envs), ("seed", seed)):
        if value is not None:
            items.append(f"{key}={value}")
    cfg = apply_overrides(cfg, items)
    return cfg, check_out(out) if out is not None else default_run_dir(cfg, config)


#: The keywords of :func:`resolve_run`: the ones of :func:`train_from_options` that name the run.
_RUN_OPTIONS = tuple(inspect.signature(resolve_run).parameters)


def train_from_options(**options: Any) -> TrainResult:
    """``vo-gym train`` as a function: :func:`resolve_run`'s keywords name the run: the configuration of
    ``config`` (a name or a YAML file; default the shipped one of ``env``), the options and ``overrides``
    (``key=value``) applied on top, trained in ``out`` (default :func:`default_run_dir`:
    ``runs/<config or EnvName>/<algo>-seed<seed>``). The other keywords go to :func:`train` (the signature,
    :data:`_SIGNATURE`, lists both)."""
    _SIGNATURE.bind(**options)  # (an unknown keyword: the TypeError names it, before anything runs)
    run_options = {key: options.pop(key) for key in _RUN_OPTIONS if key in options}
    cfg, run_dir = resolve_run(**run_options)
    return train(cfg, run_dir, **options)


#: what :func:`train_from_options` takes, shown by ``help()`` and editors: :func:`resolve_run`'s keywords,
#: then :func:`train`'s own
_SIGNATURE = inspect.Signature(
    [
        *inspect.signature(resolve_run).parameters.values(),
        *(p for name, p in inspect.signature(train).parameters.items() if name not in ("cfg", "out")),
    ],
    return_annotation=inspect.signature(train).return_annotation,
)
train_from_options.__signature__ = _SIGNATURE  # type: ignore[attr-defined]
