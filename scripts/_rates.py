"""Steps per second of a Gymnasium env under random actions, what the env benchmarks share
(``benchmark_env.py``, ``benchmark_drive.py``; import it from a script in this folder:
``from _rates import ...``)."""

from __future__ import annotations

import time
from collections.abc import Callable

import gymnasium as gym

#: a clock, seconds
Clock = Callable[[], float]


def random_actions(env: gym.Env | gym.vector.VectorEnv, seed: int, n: int) -> list:
    """Reset ``env`` with ``seed`` and draw ``n`` random actions from its seeded action space."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    return [env.action_space.sample() for _ in range(n)]


def per_second(
    run: Callable[[], None],
    steps_per_run: int,
    seconds: float,
    clock: Clock = time.perf_counter,
) -> float:
    """Steps per second of ``run()`` (``steps_per_run`` steps a call), repeated for about ``seconds`` of
    ``clock``."""
    steps = 0
    start = clock()
    while True:
        run()
        steps += steps_per_run
        elapsed = clock() - start
        if elapsed >= seconds:
            return steps / elapsed


def rate(env: gym.Env, seconds: float, seed: int, n: int, clock: Clock = time.perf_counter) -> float:
    """Steps per second of a single ``env`` over about ``seconds`` of ``n`` random actions played in a loop,
    the env reset as its episodes end."""
    actions = random_actions(env, seed, n)

    def run() -> None:
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()

    return per_second(run, len(actions), seconds, clock)


def rate_vec(
    env: gym.vector.VectorEnv,
    seconds: float,
    seed: int,
    n: int,
    clock: Clock = time.perf_counter,
) -> float:
    """Steps per second (sub-env steps) of a vector ``env``, which resets its sub-envs itself, over about
    ``seconds`` of ``n`` random actions played in a loop."""
    actions = random_actions(env, seed, n)

    def run() -> None:
        for a in actions:
            env.step(a)

    return per_second(run, len(actions) * env.num_envs, seconds, clock)
