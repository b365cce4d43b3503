"""The learned designs' extra wrappers, for single envs and for stable-baselines3 vector envs.

Single envs (named in a configuration's ``wrappers`` list, see :data:`vo_gym.agents.run_config.WRAPPERS`):

- :class:`FrameStack` (``frame_stack: {n: 4}``): the observation is the last ``n`` observations
  concatenated, oldest first, zeros before the episode's first one (what stable-baselines3's
  ``VecFrameStack`` gives a 1-D observation);
- :class:`DiscreteLambda` (``discrete_lambda: {values: [...]}``): a ``Discrete(len(values))`` action
  choosing λ among ``values``.

With ``vec_env: native`` the envs are one vector env (:func:`vo_gym.sim.sb3.native_vec_env`), which
has vector versions of ``fitness_reward`` and ``rescale_action`` only; the others are applied to the
SB3 ``VecEnv`` with the same arithmetic per sub-env: :func:`sb3_vec_wrapper` gives
``collision_penalty``, ``residual_lambda``, ``discrete_lambda`` (below) and ``frame_stack``
(SB3's ``VecFrameStack``). The tests compare both paths step by step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from vo_gym.core.config import check_real

__all__ = ["FrameStack", "DiscreteLambda", "check_lambda_values", "sb3_vec_wrapper", "VEC_LEVEL_WRAPPERS"]


def _check_n(n: Any) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= 64:
        raise ValueError(f"frame_stack: n must be a whole number in [1, 64], got {n!r}")
    return int(n)


def check_lambda_values(values: Any) -> np.ndarray:
    """``values`` as a 1-D float array of at least two distinct finite λ in [0, 1] (``ValueError`` otherwise)."""
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"discrete_lambda: values must be a list of λ in [0, 1], got {values!r}") from None
    if (
        arr.ndim != 1
        or arr.size < 2
        or not np.all(np.isfinite(arr))
        or np.any(arr < 0)
        or np.any(arr > 1)
        or np.unique(arr).size != arr.size
    ):
        raise ValueError(f"discrete_lambda: values must be >= 2 distinct λ in [0, 1], got {values!r}")
    return arr


def _stacked_space(space: gym.Space, n: int) -> gym.spaces.Box:
    if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
        raise ValueError(f"frame_stack needs a 1-D Box observation space, got {space!r}")
    return gym.spaces.Box(np.tile(space.low, n), np.tile(space.high, n), dtype=space.dtype)


class FrameStack(gym.Wrapper):
    """The last ``n`` observations, concatenated oldest first; zeros stand for those before the reset."""

    def __init__(self, env: gym.Env, n: int = 4) -> None:
        super().__init__(env)
        self.n = _check_n(n)
        self.observation_space = _stacked_space(env.observation_space, self.n)
        self._d = int(env.observation_space.shape[0])
        self._stack = np.zeros(self.n * self._d, dtype=self.observation_space.dtype)

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        self._stack[:] = 0
        self._stack[-self._d :] = obs
        return self._stack.copy(), info

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._stack = np.roll(self._stack, -self._d)
        self._stack[-self._d :] = obs
        return self._stack.copy(), reward, terminated, truncated, info


class DiscreteLambda(gym.ActionWrapper):
    """Action ``i`` in ``Discrete(len(values))`` sets ``lam = values[i]`` (the env's raw λ action)."""

    def __init__(self, env: gym.Env, values: Sequence[float] = (0.1, 0.2, 0.3)) -> None:
        super().__init__(env)
        space = env.action_space
        if not isinstance(space, gym.spaces.Box) or space.shape != (1,):
            raise ValueError(f"DiscreteLambda expects a Box action space of shape (1,), got {space!r}")
        self.values = check_lambda_values(values)
        self.action_space = gym.spaces.Discrete(self.values.size)

    def action(self, action: Any) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if (
            a.shape != (1,)
            or not math.isfinite(a[0])
            or a[0] != round(a[0])
            or not 0 <= a[0] < self.values.size
        ):
            raise ValueError(f"action must be an index in [0, {self.values.size - 1}], got {action!r}")
        return np.array([self.values[int(a[0])]], dtype=np.float32)


#: the wrapper names that, with ``vec_env: native``, are applied to the SB3 VecEnv (the others are the
#: native env's own vector wrappers)
VEC_LEVEL_WRAPPERS = ("collision_penalty", "residual_lambda", "discrete_lambda", "frame_stack")


def sb3_vec_wrapper(venv: Any, name: str, kwargs: dict[str, Any]) -> Any:
    """``venv`` (an SB3 ``VecEnv``) wrapped by the vector version of the wrapper ``name``."""
    from stable_baselines3.common.vec_env import VecEnvWrapper, VecFrameStack

    if name == "frame_stack":
        n = _check_n(kwargs.get("n", 4))
        out = VecFrameStack(venv, n_stack=n)
        out.observation_space = _stacked_space(venv.observation_space, n)  # tiled bounds, as FrameStack's
        return out

    if name == "collision_penalty":
        penalty = check_real("penalty", kwargs.get("penalty", 100.0), nonnegative=True)

        class _Collision(VecEnvWrapper):
            def reset(self):
                return self.venv.reset()

            def step_wait(self):
                obs, rewards, dones, infos = self.venv.step_wait()
                hit = np.array([bool(i.get("collided", False)) for i in infos])
                return obs, rewards - np.float32(penalty) * hit, dones, infos

        return _Collision(venv)

    if name == "residual_lambda":
        base = check_real("base", kwargs.get("base", 0.2), nonnegative=True)
        scale = check_real("scale", kwargs.get("scale", 0.5), positive=True)
        space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

        class _Residual(VecEnvWrapper):
            def __init__(self, v: Any) -> None:
                super().__init__(v, action_space=space)

            def reset(self):
                return self.venv.reset()

            def step_async(self, actions: np.ndarray) -> None:
                a = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, 1)
                if not np.all(np.isfinite(a)):
                    raise ValueError(f"actions must be finite numbers in [-1, 1], got {actions!r}")
                lam = np.clip(base + scale * np.clip(a, -1.0, 1.0), 0.0, 1.0)
                self.venv.step_async(lam.astype(np.float32))

            def step_wait(self):
                return self.venv.step_wait()

        return _Residual(venv)

    if name == "discrete_lambda":
        values = check_lambda_values(kwargs.get("values", (0.1, 0.2, 0.3)))
        space = gym.spaces.Discrete(values.size)

        class _Discrete(VecEnvWrapper):
            def __init__(self, v: Any) -> None:
                super().__init__(v, action_space=space)

            def reset(self):
                return self.venv.reset()

            def step_async(self, actions: np.ndarray) -> None:
                idx = np.asarray(actions).reshape(-1).astype(np.int64)
                if idx.shape != (self.num_envs,) or np.any(idx < 0) or np.any(idx >= values.size):
                    raise ValueError(f"actions must be indices in [0, {values.size - 1}], got {actions!r}")
                self.venv.step_async(values[idx].reshape(-1, 1).astype(np.float32))

            def step_wait(self):
                return self.venv.step_wait()

        return _Discrete(venv)

    raise ValueError(
        f"wrapper {name!r} has no SB3 vector version; expected one of {list(VEC_LEVEL_WRAPPERS)}"
    )
