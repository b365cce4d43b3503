"""Benchmark: episodes per second of ``vo_gym/LambdaTuning-v0``, single env against vector envs, in one run.

For each case (the paper's test case with its first robot, ``fixed``; random robots on
``paper-a3``, ``random-robots``; random robots on random scenarios, ``random``) it times:

- the single env through ``gym.make`` (``reset`` then ``step``, episode after episode);
- ``gym.make_vec(..., vectorization_mode="sync")`` (a ``SyncVectorEnv`` of single envs);
- the native vector env, ``gym.make_vec(..., vectorization_mode="vector_entry_point")``, in Gymnasium's
  default next-step autoreset (every other step starts new episodes) and with ``autoreset_mode="SameStep"``
  (every step rolls out);
- :meth:`LambdaTuningVectorEnv.evaluate`, K lam per configuration in one rollout without the paths
  (what a lam table or a regret evaluation needs), as rows (paths) per second;

at N = 64, 256 and 1024 envs. An episode is one reset and one step (the step rolls out the whole path).
Each figure is the best of ``--repeats`` timed runs of about ``--episodes`` episodes.

    python scripts/benchmark_lambda_tuning.py [--sizes 64,256,1024] [--cases fixed,random-robots,random]
        [--episodes 4096] [--repeats 3] [--cores 0]

By default the process is pinned to one core (``--cores 0``), as the figures are per core.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings

import gymnasium as gym
import numpy as np

import vo_gym  # noqa: F401  (registers the envs)
from vo_gym.core.config import StepSizeWarning

ENV_ID = "vo_gym/LambdaTuning-v0"
CASES = {
    "fixed": {},
    "random-robots": {"randomize": True},
    "random": {"randomize": True, "scenario": "random"},
}


def best_rate(fn, repeats: int) -> float:
    """The best of ``repeats`` calls of ``fn() -> count``: count per second."""
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        n = fn()
        best = max(best, n / (time.perf_counter() - t0))
    return best


def single_rate(kwargs: dict, episodes: int, repeats: int) -> float:
    env = gym.make(ENV_ID, **kwargs)
    env.reset(seed=0)
    action = np.array([0.5], dtype=np.float32)

    def run() -> int:
        for _ in range(episodes):
            env.reset()
            env.step(action)
        return episodes

    rate = best_rate(run, repeats)
    env.close()
    return rate


def vector_rate(envs, n: int, episodes: int, repeats: int) -> float:
    """Episodes per second: steps until about ``episodes`` episodes ended (``terminated``)."""
    envs.reset(seed=0)
    actions = np.full((n, 1), 0.5, dtype=np.float32)
    steps = max(2, 2 * (-(-episodes // n)))

    def run() -> int:
        done = 0
        for _ in range(steps):
            done += int(envs.step(actions)[2].sum())
        return done

    rate = best_rate(run, repeats)
    envs.close()
    return rate


def evaluate_rate(kwargs: dict, n: int, k: int, rows: int, repeats: int) -> float:
    """Rows per second of ``evaluate`` with ``k`` lam per configuration (new configurations each call)."""
    envs = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    envs.reset(seed=0)
    lams = np.tile(np.linspace(0.0, 1.0, k), (n, 1))
    calls = max(1, -(-rows // (n * k)))

    def run() -> int:
        for _ in range(calls):
            envs.unwrapped.evaluate(lams, record_paths=False)
        return calls * n * k

    rate = best_rate(run, repeats)
    envs.close()
    return rate


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="64,256,1024", help="numbers of envs, comma separated")
    ap.add_argument("--cases", default=",".join(CASES), help=f"cases among {', '.join(CASES)}")
    ap.add_argument("--episodes", type=int, default=4096, help="episodes per timed run (about)")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per figure (best kept)")
    ap.add_argument("--k", type=int, default=16, help="lam per configuration for evaluate")
    ap.add_argument("--cores", default="0", help="pin to these cores ('' to not pin)")
    args = ap.parse_args(argv)
    if args.repeats < 1 or args.episodes < 1 or args.k < 1:
        raise SystemExit("--repeats, --episodes and --k must be >= 1")
    cases = [c for c in args.cases.split(",") if c]
    bad = [c for c in cases if c not in CASES]
    if bad:
        raise SystemExit(f"--cases: unknown {bad}; expected some of {', '.join(CASES)}")
    sizes = [int(s) for s in args.sizes.split(",")]
    if args.cores and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {int(c) for c in args.cores.split(",")})
    warnings.simplefilter("ignore", StepSizeWarning)  # random steps may exceed the radius
    print("vo-gym LambdaTuning-v0 benchmark: episodes/s (one reset + one whole-path step)")
    print(f"python {platform.python_version()}, numpy {np.__version__}, gymnasium {gym.__version__}, "
          f"cores {sorted(os.sched_getaffinity(0))}")  # fmt: skip
    header = f"{'case':<14} {'N':>5} {'single (make)':>14} {'sync':>10} {'native':>10} {'native same':>12} {'native/single':>13} {'native/sync':>11} {'evaluate rows/s':>16}"
    print(header)
    print("-" * len(header))
    for case in cases:
        kw = CASES[case]
        single_episodes = max(64, args.episodes // 8)  # the single env is the slow side
        single = single_rate(kw, single_episodes, args.repeats)
        for n in sizes:
            sync = vector_rate(gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync", **kw), n,
                               max(n, args.episodes // 4), args.repeats)  # fmt: skip
            nat = vector_rate(gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kw),
                              n, args.episodes, args.repeats)  # fmt: skip
            same = vector_rate(
                gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode="SameStep",
                             **kw), n, args.episodes, args.repeats,
            )  # fmt: skip
            ev = evaluate_rate(kw, n, args.k, args.episodes * 4, args.repeats)
            print(
                f"{case:<14} {n:>5} {single:>14,.0f} {sync:>10,.0f} {nat:>10,.0f} {same:>12,.0f} "
                f"{nat / single:>12.1f}x {nat / sync:>10.1f}x {ev:>16,.0f}"
            )
    print("native: next-step autoreset (Gymnasium's default); native same: autoreset_mode='SameStep'")
    print(f"evaluate: LambdaTuningVectorEnv.evaluate(record_paths=False), {args.k} lam per configuration, paths/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
