"""What the native vector envs (``LambdaTuningVectorEnv``, ``VirtualObstacleVectorEnv``) share: the checks of
their own arguments (their configuration is :mod:`vo_gym.sim.envs.config`'s) and the seed each env gets at a
reset."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from vo_gym.core.config import check_real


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


def start_native(
    env: Any,
    config_cls: type,
    config: Any,
    kwargs: Mapping[str, Any],
    num_envs: Any,
    autoreset_mode: Any,
    max_episode_steps: Any,
    render_mode: Any,
) -> int:
    """The common start of a native vector env's ``__init__``: the vector arguments checked, the
    configuration made (``config_cls``, from ``env.default_config()``, ``config`` and ``kwargs``), and
    ``config``, ``max_episode_steps``, ``num_envs``, ``autoreset_mode``, ``metadata`` and ``render_mode`` set
    on ``env``. Returns ``num_envs``."""
    from vo_gym.sim.envs.config import make_config

    n_envs, mode = check_vector_arguments(num_envs, autoreset_mode)
    refuse_render_mode(render_mode)
    env.config = make_config(config_cls, env.default_config(), config, kwargs, type(env).__name__)
    env.max_episode_steps = check_time_limit(max_episode_steps)
    env.num_envs = int(n_envs)
    env.autoreset_mode = mode
    env.metadata = {**type(env).metadata, "autoreset_mode": mode}
    env.render_mode = None
    return env.num_envs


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
