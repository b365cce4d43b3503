"""What the native vector envs share: their constructor (:class:`NativeVectorEnv`, the arguments
``gym.make_vec`` passes to a ``vector_entry_point``; their configuration is :mod:`vo_gym.sim.envs.config`'s),
the seed each env gets at a reset, and the episode loop of the one-step ones (:class:`OneStepVectorEnv`,
``LambdaTuning-v0``'s and ``SceneLambda-v0``'s: one λ per episode)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from vo_gym.core.config import check_real, real_array
from vo_gym.sim.envs.config import make_config


def check_vector_arguments(num_envs: Any, autoreset_mode: Any) -> tuple[float, AutoresetMode]:
    """``num_envs`` (a whole number >= 1) and ``autoreset_mode`` (``"NextStep"`` or ``"SameStep"``),
    checked."""
    n_envs = check_real("num_envs", num_envs, positive=True, integer=True)
    try:
        mode = autoreset_mode if isinstance(autoreset_mode, AutoresetMode) else AutoresetMode(autoreset_mode)
    except ValueError:
        mode = None
    if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        raise ValueError(f"autoreset_mode must be 'NextStep' or 'SameStep', got {autoreset_mode!r}")
    return n_envs, mode


def refuse_render_mode(render_mode: Any) -> None:
    """Raise a ``ValueError`` for a render mode other than None: the native vector envs do not render."""
    if render_mode is not None:
        raise ValueError(
            f"render_mode={render_mode!r} is not supported by the native vector env: use "
            "gym.make_vec(..., vectorization_mode='sync')"
        )


def check_time_limit(max_episode_steps: Any) -> int | None:
    """``max_episode_steps`` (None, or a whole number >= 1: gymnasium's ``TimeLimit``), checked."""
    if max_episode_steps is None:
        return None
    return int(check_real("max_episode_steps", max_episode_steps, positive=True, integer=True))


def reset_request(
    seed: int | Sequence[int | None] | None, options: Any, n: int
) -> tuple[list[int | None], dict[str, Any], np.ndarray]:
    """A one-step native vector env's ``reset(seed=, options=)`` checked: each env's seed
    (:func:`vector_seeds`), the options without ``reset_mask``, and the envs to reset (all, or those of
    ``options["reset_mask"]``, a bool array of shape ``(n,)`` with a True value, as Gymnasium's sync env
    takes it)."""
    seeds = vector_seeds(seed, n)
    if options is not None and not isinstance(options, dict):
        raise ValueError(f"options must be a dict or None, got {options!r}")
    options = dict(options or {})
    mask = options.pop("reset_mask", None)
    if mask is None:
        return seeds, options, np.arange(n)
    if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (n,) and mask.any()):
        raise ValueError(
            f"options['reset_mask'] must be a bool numpy array of shape ({n},) with a True value, "
            f"got {mask!r}"
        )
    return seeds, options, np.flatnonzero(mask)


def vector_seeds(seed: int | Sequence[int | None] | None, n: int) -> list[int | None]:
    """The seed of each of ``n`` envs: ``None`` for all, ``seed + i`` for an int, or a list of ``n`` seeds
    (Gymnasium's rule for a vector env's reset)."""
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        return [int(seed) + i for i in range(n)]
    if isinstance(seed, Sequence) and not isinstance(seed, str) and len(seed) == n:
        return list(seed)
    raise ValueError(f"seed must be None, an int or a list of {n} seeds, got {seed!r}")


def lam_action(action: Any) -> float:
    """A one-step env's action checked: λ as a number or an array of shape ``(1,)``, finite, clipped to
    ``[0, 1]`` (the single envs'; their vector envs check each row alike, :meth:`OneStepVectorEnv._actions`
    and ``_check_lam``)."""
    a = real_array("action", action, what="lam, a number or an array of shape (1,)")
    if a.shape not in ((), (1,)):
        raise ValueError(f"action must be lam, of shape (1,), got shape {a.shape}")
    a = a.reshape(1)
    if not math.isfinite(a[0]):
        raise ValueError(f"action must be a finite lam in [0, 1], got {a[0]!r}")
    return float(np.clip(a[0], 0.0, 1.0))


def lam_grid(lams: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The λ of an ``evaluate`` over ``n`` rows (envs or scenes), checked: finite numbers of shape ``(n,)``
    (one per row) or ``(n, K)`` (K per row). Returns them as a float64 array of that shape and the row of
    each of them, flattened (row ``i``'s λ ``k`` is entry ``i * K + k``)."""
    try:
        arr = np.asarray(lams, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"lams must be an array of shape ({n},) or ({n}, K), got {lams!r}") from exc
    if arr.ndim not in (1, 2) or arr.shape[0] != n or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ValueError(f"lams must be finite numbers of shape ({n},) or ({n}, K), got shape {arr.shape}")
    k = 1 if arr.ndim == 1 else arr.shape[1]
    return arr, np.repeat(np.arange(n), k)


class NativeVectorEnv(VectorEnv):
    """A native vector env: N envs of one configuration computed together (not N single envs).

    The constructor takes what ``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point",
    **kwargs)`` passes: the vector arguments are checked, the configuration is made (the class of
    ``default_config()``, from it, ``config`` and ``kwargs``, as the single env makes it) and ``config``,
    ``max_episode_steps``, ``num_envs``, ``autoreset_mode``, ``metadata`` and ``render_mode`` are set; then
    :meth:`_setup` (the subclass's) makes the spaces and the state. Rendering is refused.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        *,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        config: Any = None,
        **kwargs: Any,
    ) -> None:
        n_envs, mode = check_vector_arguments(num_envs, autoreset_mode)
        refuse_render_mode(render_mode)
        base = self.default_config()
        self.config = make_config(type(base), base, config, kwargs, type(self).__name__)
        self.max_episode_steps = check_time_limit(max_episode_steps)
        self.num_envs = int(n_envs)
        self.autoreset_mode = mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.render_mode = None
        self._setup()

    @classmethod
    def default_config(cls) -> Any:
        """The configuration the env starts from (the single env's ``default_config()``)."""
        raise NotImplementedError

    def _setup(self) -> None:
        """The spaces and the state of ``self.num_envs`` envs of ``self.config``."""
        raise NotImplementedError


class OneStepVectorEnv(NativeVectorEnv):
    """A native vector env of one-step episodes: the action is one λ per env, a step ends every episode.

    It behaves as N single envs in a ``gymnasium.vector.SyncVectorEnv``: ``reset`` (seeds ``seed + i``, a
    list of seeds or None; ``options["reset_mask"]`` resets only those envs), ``step`` with both autoreset
    modes (next-step: a step after the episodes end starts new ones, its actions ignored and its rewards 0;
    same-step: the new episodes' observations at once, the ended ones' in ``info["final_obs"]`` and
    ``info["final_info"]``) and gymnasium's ``TimeLimit`` (``max_episode_steps=1`` truncates every episode).

    A subclass's :meth:`_setup` calls :meth:`_start` with its spaces, and it gives
    :meth:`_reset_rows` (new episodes for some envs), :meth:`_play` (their rewards and infos for λ),
    :meth:`_reset_infos` and, where a reset's options need a check of their own, :meth:`_reset_options`.
    """

    def _start(self, observation_space: Any, action_space: Any) -> None:
        """The spaces, and the state every one-step env keeps: each env's generator, scenario, observation,
        whether it autoresets at the next step."""
        N = self.num_envs
        self.single_observation_space, self.single_action_space = observation_space, action_space
        self.observation_space = batch_space(observation_space, N)
        self.action_space = batch_space(action_space, N)
        self._rngs: list[np.random.Generator | None] = [None] * N
        self._scenarios: list[Any] = [None] * N
        self._obs = np.zeros((N,) + observation_space.shape, dtype=np.float32)
        self._autoreset = np.zeros(N, dtype=bool)
        self._started = False

    @property
    def scenarios(self) -> list[Any]:
        """Each env's scenario in its current episode (a :class:`~vo_gym.core.scenarios.Scenario`, or None
        before its first reset)."""
        return list(self._scenarios)

    # -- gymnasium API -----------------------------------------------------------------------------
    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset every env (seeds ``seed + i``, a list of seeds, or None); ``options`` as the single env's,
        and ``options["reset_mask"]`` (a bool array of shape ``(num_envs,)``) resets only those envs, as
        Gymnasium's sync env does."""
        seeds, options, ids = reset_request(seed, options, self.num_envs)
        options = self._reset_options(options, [seeds[i] for i in ids])
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            super().reset(seed=int(seed))  # the vector env's own np_random, as Gymnasium's envs seed it
        self._autoreset[ids] = False
        self._renew(ids, [seeds[i] for i in ids], options)
        return self._obs.copy(), self._reset_infos(ids)

    def _renew(self, ids: np.ndarray, seeds: Sequence[int | None], options: Any) -> None:
        """:meth:`_reset_rows`, the envs not started until every one has its episode (a reset or an autoreset
        that fails leaves them needing a reset)."""
        self._started = False
        self._reset_rows(ids, seeds, options)
        self._started = True

    def step(self, actions: Any):
        if not self._started:
            raise ResetNeeded("call reset() before step()")
        N = self.num_envs
        lam = self._actions(actions)
        resetting = (
            self._autoreset.copy() if self.autoreset_mode == AutoresetMode.NEXT_STEP else np.zeros(N, bool)
        )
        ids = np.flatnonzero(~resetting)
        rewards = np.zeros(N)
        terminated = np.zeros(N, dtype=bool)
        truncated = np.zeros(N, dtype=bool)
        ended: dict[str, Any] = {}
        if ids.size:
            rewards[ids], ended = self._play(ids, self._check_lam(lam[ids], ids))
            terminated[ids] = True
            truncated[ids] = self.max_episode_steps == 1  # gymnasium's TimeLimit, at its first step
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            final_obs = np.full(N, None, dtype=object)
            for i in range(N):
                final_obs[i] = self._obs[i].copy()
            self._renew(ids, [None] * ids.size, None)
            infos = self._reset_infos(ids)
            infos["final_obs"], infos["_final_obs"] = final_obs, terminated.copy()
            infos["final_info"], infos["_final_info"] = ended, terminated.copy()
        else:
            back = np.flatnonzero(resetting)
            if back.size:
                self._renew(back, [None] * back.size, None)
            infos = {**ended, **self._reset_infos(np.arange(N))}
            self._autoreset = terminated | truncated
        return self._obs.copy(), rewards, terminated, truncated, infos

    def _evaluation(self, lams: Any) -> tuple[np.ndarray, np.ndarray]:
        """An ``evaluate``'s λ checked (:func:`lam_grid` over the envs) once the envs have episodes."""
        if not self._started:
            raise ResetNeeded("call reset() before evaluate()")
        return lam_grid(lams, self.num_envs)

    # -- what a subclass gives ---------------------------------------------------------------------
    def _reset_options(self, options: dict[str, Any], seeds: Sequence[int | None]) -> Any:
        """A reset's options (without ``reset_mask``) checked, as :meth:`_reset_rows` takes them, with the
        seeds of the envs it resets; by default as they are."""
        return options

    def _reset_rows(self, ids: np.ndarray, seeds: Sequence[int | None], options: Any) -> None:
        """New episodes for the envs ``ids`` (a seed each, or None: drawn from its generator); ``options``
        None at an autoreset."""
        raise NotImplementedError

    def _play(self, ids: np.ndarray, lam: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """The episodes of the envs ``ids`` played with ``lam`` (finite, in [0, 1]): their rewards and the
        step's infos (the single env's, stacked with their ``_key`` masks, the reset's among them)."""
        raise NotImplementedError

    def _reset_infos(self, ids: np.ndarray) -> dict[str, Any]:
        """The infos of a reset of the envs ``ids``, stacked with their ``_key`` masks."""
        raise NotImplementedError

    # -- internals ---------------------------------------------------------------------------------
    def _actions(self, actions: Any) -> np.ndarray:
        N = self.num_envs
        a = real_array("actions", actions, what=f"lam per env, an array of shape ({N}, 1)")
        if a.shape not in ((N, 1), (N,)):
            raise ValueError(f"actions must be lam per env, of shape ({N}, 1), got shape {a.shape}")
        return a.reshape(N)

    @staticmethod
    def _check_lam(lam: np.ndarray, ids: np.ndarray) -> np.ndarray:
        bad = ~np.isfinite(lam)
        if bad.any():
            j = int(np.argmax(bad))
            raise ValueError(
                f"action must be a finite lam in [0, 1], got {float(lam[j])!r} (env {int(ids[j])})"
            )
        return np.clip(lam, 0.0, 1.0)
