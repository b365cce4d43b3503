"""Watching a trained policy act: the episodes of a ``vo-gym train`` run, rendered (``vo-gym play --run``,
like rl-baselines3-zoo's ``enjoy``).

:class:`RunWatcher` loads the run's policy from ``policy.safetensors`` and ``config.yml`` without
unpickling anything (:func:`~vo_gym.agents.rl.policy_files.load_run`) and plays it deterministically on
the run's env, made as an evaluation makes it (the run's env arguments, then its wrappers:
:func:`~vo_gym.agents.rl.episodes.make_eval_env`), with a render mode:

- a run on ``VirtualObstacle-v0`` (adaptive λ): the policy chooses λ at every step from what it
  observes; the episode is the env's, its frames the env's;
- a run on ``LambdaTuning-v0`` (amortised λ): an episode is one step, the action λ for a whole path.
  ``reset(seed)`` draws the robot (or takes the one given), the policy chooses λ, and the path of that
  λ is played in ``VirtualObstacle-v0`` with the same robot, scenario, gains, fitness weights and step
  budget, with exact sensing, which traces the core planner's path point for point: the frames show
  the very path the one-step env scored.

The episodes run through :func:`~vo_gym.agents.rl.episodes.run_episode`, the loop of the evaluation;
its ``on_step`` hook receives each frame's env.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym

from vo_gym.agents.rl.config import apply_wrappers
from vo_gym.agents.rl.episodes import Episode, make_eval_env, run_episode
from vo_gym.agents.rl.policies import LearnedPolicy, StaticLambdaPolicy
from vo_gym.agents.rl.policy_files import load_run

__all__ = ["WATCHABLE", "Watched", "RunWatcher"]

#: The env ids whose runs can be watched, and how (``adaptive``: λ per step; ``amortised``: λ per path).
WATCHABLE = {"vo_gym/VirtualObstacle-v0": "adaptive", "vo_gym/LambdaTuning-v0": "amortised"}

#: What a run on VirtualObstacle-v0 may be watched with besides its own env arguments.
ADAPTIVE_OVERRIDES = ("scenario", "guide", "max_steps")
#: What a run on LambdaTuning-v0 may be watched with: the scenario and the robot of every episode.
AMORTISED_OVERRIDES = ("scenario", "diameter", "step", "margin")


@dataclass
class Watched:
    """One watched episode: the :class:`~vo_gym.agents.rl.episodes.Episode` in ``VirtualObstacle-v0``
    and its last ``info``; for an amortised run also the λ the policy chose, the robot and the one-step
    env's ``info``."""

    episode: Episode
    info: dict[str, Any]
    lam: float | None = None
    robot: dict[str, float] | None = None
    tuning_info: dict[str, Any] | None = None


class RunWatcher:
    """The policy of a ``vo-gym train`` run, playing rendered episodes of its env.

    Args:
        run: the run directory (or a policy file inside one).
        which: ``final``, ``best`` or ``latest`` (see :func:`~vo_gym.agents.rl.policy_files.load_run`).
        overrides: env arguments that replace the run's: for an adaptive run ``scenario``, ``guide``
            and ``max_steps``; for an amortised run ``scenario`` and the robot (``diameter``, ``step``,
            ``margin``, passed to every reset; the others are drawn as in training). Anything else is
            refused: the policy was trained with the run's own.
        render_mode: ``"rgb_array"`` or ``"human"``; ``render_size``: pixels.
    """

    def __init__(
        self,
        run: str | Path,
        which: str = "final",
        *,
        overrides: Mapping[str, Any] | None = None,
        render_mode: str = "rgb_array",
        render_size: int = 600,
        trust_pickle: bool = False,
    ) -> None:
        model, cfg = load_run(run, which, trust_pickle=trust_pickle)
        env_id = cfg["env_id"].split(":")[-1]
        if env_id not in WATCHABLE:
            raise ValueError(
                f"--run {str(run)!r} was trained on {env_id!r}: play shows runs on {sorted(WATCHABLE)}"
            )
        self.mode = WATCHABLE[env_id]
        self.config = cfg
        self.model = model
        given = {k: v for k, v in dict(overrides or {}).items() if v is not None}
        allowed = ADAPTIVE_OVERRIDES if self.mode == "adaptive" else AMORTISED_OVERRIDES
        bad = sorted(set(given) - set(allowed))
        if bad:
            raise ValueError(
                f"--run {str(run)!r} ({env_id}): {', '.join('--' + b.replace('_', '-') for b in bad)} "
                f"cannot be changed, the policy was trained with its run's; expected only "
                f"{', '.join('--' + a.replace('_', '-') for a in allowed)}"
            )
        self.render = {"render_mode": render_mode, "render_size": int(render_size)}
        self.policy = LearnedPolicy(
            name=f"{cfg['algo']} ({run})", env_kwargs={}, wrappers=tuple(cfg["wrappers"]), model=model
        )
        if self.mode == "adaptive":
            self.env_kwargs = {**cfg["env_kwargs"], **given}
            self._env = make_eval_env(self.policy, self.env_kwargs, self.render)
            self._robot: dict[str, float] = {}
        else:
            scenario = {"scenario": given["scenario"]} if "scenario" in given else {}
            self.env_kwargs = {**cfg["env_kwargs"], **scenario}
            self._robot = {k: float(given[k]) for k in ("diameter", "step", "margin") if k in given}
            made = gym.make(env_id, **self.env_kwargs, record_path=True)  # the path in the step's info
            self._env = apply_wrappers(made, cfg["wrappers"])
            self.policy.check_env(self._env)

    def episode(
        self, seed: int, on_step: Callable[[gym.Env, dict[str, Any], bool], None] | None = None
    ) -> Watched:
        """Play the episode of ``seed`` (``on_step(env, info, done)`` after the reset and each step)."""
        if self.mode == "adaptive":
            ep = run_episode(self._env, self.policy, seed, _keep_last(on_step, holder := {}))
            return Watched(ep, holder["info"])
        return self._amortised(seed, on_step)

    def _amortised(self, seed: int, on_step: Any) -> Watched:
        env = self._env
        obs, _ = env.reset(seed=int(seed), options=dict(self._robot) or None)
        _, _, _, _, tuning = env.step(self.policy.act(obs))
        base = env.unwrapped
        robot = base.robot
        cfg = base.config
        static = StaticLambdaPolicy(name=f"lam {tuning['lam']:.4g}", lam=float(tuning["lam"]))
        kwargs = {
            "scenario": base.scenario,
            "diameter": robot.diameter,
            "step": robot.step,
            "margin": robot.margin,
            "sensing": "exact",  # the core planner's path, point for point
            "fitness": cfg.fitness,
            "planner": cfg.planner,
        }
        if cfg.field is not None:
            kwargs["field"] = cfg.field
        show = make_eval_env(static, kwargs, self.render)
        try:
            ep = run_episode(show, static, seed, _keep_last(on_step, holder := {}))
        finally:
            show.close()
        return Watched(
            ep,
            holder["info"],
            lam=float(tuning["lam"]),
            robot={"diameter": robot.diameter, "step": robot.step, "margin": robot.margin},
            tuning_info=dict(tuning),
        )

    def close(self) -> None:
        self._env.close()


def _keep_last(on_step: Any, holder: dict[str, Any]) -> Callable[[gym.Env, dict[str, Any], bool], None]:
    def hook(env: gym.Env, info: dict[str, Any], done: bool) -> None:
        holder["info"] = dict(info)
        if on_step is not None:
            on_step(env, info, done)

    return hook
