"""Steps per second of ``vo_gym/VirtualObstacle-v0`` against Gymnasium's ``CartPole-v1``, in one run.

Both envs are made with ``gym.make`` and stepped with random actions, resetting when an episode ends
(resets are part of the cost, as in training). The VirtualObstacle env runs its default
configuration on random scenarios (10 obstacles, the default lidar); ``--also-exact`` adds the
exact-sensing variants. To share the machine's noise fairly, the envs are measured in alternating
rounds and the median rate of each is reported.

    python scripts/benchmark_env.py              # about 20 s
    python scripts/benchmark_env.py --rounds 3 --seconds 1
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

import vo_gym  # noqa: F401  (registers the envs)


def rate(env: gym.Env, seconds: float, seed: int) -> float:
    """Steps per second of ``env`` over about ``seconds`` of random actions."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(1024)]
    steps = 0
    start = time.perf_counter()
    while True:
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        steps += len(actions)
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return steps / elapsed


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=2.0, help="seconds per env per round (default 2)")
    p.add_argument("--rounds", type=int, default=5, help="alternating rounds (default 5)")
    p.add_argument(
        "--n-obstacles", type=int, default=10, help="obstacles of the random scenarios (default 10)"
    )
    p.add_argument(
        "--also-exact", action="store_true", help="also measure sensing='exact' (with and without the scan)"
    )
    args = p.parse_args(argv)

    configs = {"VirtualObstacle-v0 (random, lidar)": dict(scenario="random", n_obstacles=args.n_obstacles)}
    if args.also_exact:
        configs["VirtualObstacle-v0 (random, exact)"] = dict(
            scenario="random", n_obstacles=args.n_obstacles, sensing="exact"
        )
        configs["VirtualObstacle-v0 (random, exact, no scan)"] = dict(
            scenario="random", n_obstacles=args.n_obstacles, sensing="exact", lidar_beams=0
        )
    envs = {name: gym.make("vo_gym/VirtualObstacle-v0", **kw) for name, kw in configs.items()}
    envs["CartPole-v1"] = gym.make("CartPole-v1")
    rates: dict[str, list[float]] = {name: [] for name in envs}
    for k in range(args.rounds):
        for name, env in envs.items():
            rates[name].append(rate(env, args.seconds, seed=k))
    med = {name: statistics.median(v) for name, v in rates.items()}
    cart = med["CartPole-v1"]
    width = max(len(n) for n in med)
    print(f"{'env':{width}s}  steps/s (median of {args.rounds})  ratio to CartPole-v1")
    for name, v in med.items():
        spread = f"[{min(rates[name]):.0f} .. {max(rates[name]):.0f}]"
        print(f"{name:{width}s}  {v:10.0f} {spread:>20s}  {v / cart:6.3f}")
    lidar = med["VirtualObstacle-v0 (random, lidar)"]
    print(f"\nratio VirtualObstacle-v0 / CartPole-v1 = {lidar / cart:.3f} (aim: >= 0.5)")
    for env in envs.values():
        env.close()
    return 0


if __name__ == "__main__":
    np.seterr(all="raise")
    raise SystemExit(main())
