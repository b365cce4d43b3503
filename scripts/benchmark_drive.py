"""Speed of the differential-drive robot: the envs' steps per second under each controller against the
holonomic robot's, the controllers' cost per decision, and the core's batched rollout (``vo_gym.core.drive``).

All in one run, on BARN's training worlds along their global paths (``--scenario``, ``guide="global-path"``,
the Jackal's 0.43 m disc, the 90-beam lidar), random actions (lam for the APF; ignored by DWA), episodes
reset as they end:

1. **Steps per second** of ``vo_gym/VirtualObstacle-v0``, the native vector env at ``--num-envs`` (1,024)
   robots and the single env (``gym.make``), for: the holonomic robot (the paper's, the baseline), the
   differential-drive robot with the APF + virtual obstacle and the tracking law, with DWA (the envs'
   compiled kernel, :func:`vo_gym.sim.dwa_fast.dwa_fast`), and with DWA through the core's NumPy kernel
   (:func:`vo_gym.core.dwa.dwa_command`, patched in: the speed before the compiled kernel). Each measured in
   alternating rounds (``--rounds``, ``--seconds`` each), the median reported, with the ratio to the
   holonomic env.
2. **The controller's cost per decision** in the native vector env during those rounds: the time of the
   controller's part of a step per robot: for the holonomic robot the APF's direction (``_apf``), for the
   differential-drive robot the command and the period's integration (``_drive``: the APF's direction and
   the tracking law, or DWA's command; the integration is the same small share in both); its share of the
   native env's time (the resets included).
3. **The core's batched rollout** (:func:`vo_gym.core.drive.drive_rollout`): ``--rows`` rows on as many BARN
   worlds (one per row) along their planned global paths, ``--periods`` periods at most, with the APF + VO
   at lam = 0.5 and with DWA (BARN's parameters); periods per second (rows x periods driven / wall time)
   and the mean decision time the rollout reports. The global paths are planned (and cached) before.

    python scripts/benchmark_drive.py                     # a few minutes
    python scripts/benchmark_drive.py --rounds 1 --seconds 1 --num-envs 256 --rows 16 --periods 100

Everything runs in one process on one thread (``--pin`` also pins it to one core).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from contextlib import contextmanager  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
from _bench import add_pin_argument, machine, pin_one_core  # noqa: E402
from _rates import rate  # noqa: E402
from _rates import rate_vec as _rate_vec  # noqa: E402

import vo_gym  # noqa: E402,F401  (registers the envs)
from vo_gym.core.drive import drive_rollout  # noqa: E402
from vo_gym.core.dwa import dwa_command  # noqa: E402
from vo_gym.sim.envs import vector as vector_module  # noqa: E402
from vo_gym.sim.envs import virtual_obstacle as single_module  # noqa: E402

ID = "vo_gym/VirtualObstacle-v0"
VARIANTS: dict[str, dict] = {
    "holonomic APF+VO": {},
    "diff-drive APF+VO": {"robot_model": "diff-drive"},
    "diff-drive DWA": {"robot_model": "diff-drive", "controller": "dwa"},
    "diff-drive DWA (core NumPy)": {"robot_model": "diff-drive", "controller": "dwa"},
}
NUMPY = "diff-drive DWA (core NumPy)"


def _numpy_dwa(state, cfg, goal, path, clearance, *, local_goal=None):
    """The core's kernel in the envs' call (what the envs ran before the compiled one)."""
    return dwa_command(state, cfg, goal, path, clearance, indexed=True, local_goal=local_goal)


@contextmanager
def _core_dwa(on: bool):
    """The envs' DWA replaced by the core's NumPy kernel while ``on``."""
    if not on:
        yield
        return
    saved = vector_module.dwa_fast, single_module.dwa_fast
    vector_module.dwa_fast = single_module.dwa_fast = _numpy_dwa
    try:
        yield
    finally:
        vector_module.dwa_fast, single_module.dwa_fast = saved


def rate_single(env: gym.Env, seconds: float, seed: int) -> float:
    return rate(env, seconds, seed, 256)


def rate_vec(env: gym.vector.VectorEnv, seconds: float, seed: int) -> float:
    return _rate_vec(env, seconds, seed, 4)


class DecisionClock:
    """The time of the native env's controller part (``_apf`` or ``_drive``) and the robots it decided for."""

    def __init__(self, env) -> None:
        self.seconds = 0.0
        self.robots = 0
        inner = env.unwrapped
        name = "_drive" if inner.config.diff_drive else "_apf"
        method = getattr(inner, name)

        def timed(*args):
            t0 = time.perf_counter()
            out = method(*args)
            self.seconds += time.perf_counter() - t0
            self.robots += int(np.count_nonzero(args[6])) if name == "_drive" else inner.num_envs
            return out

        setattr(inner, name, timed)

    @property
    def per_decision(self) -> float:
        return self.seconds / max(self.robots, 1)


def core_rollouts(rows: int, periods: int, seed: int) -> None:
    """Periods per second of :func:`drive_rollout` with each controller on ``rows`` BARN worlds."""
    rng = np.random.default_rng(seed)
    worlds = [f"barn:{k}" for k in rng.choice(300, size=rows, replace=rows > 300)]
    print(
        f"\ncore batched rollout (vo_gym.core.drive.drive_rollout): {rows} rows on {len(set(worlds))} BARN "
        f"worlds along their global paths, at most {periods} periods"
    )
    drive_rollout(worlds, "apf", lam=0.5, guide="plan", max_periods=1, record_paths=False)  # plans them
    print(f"{'controller':24s} {'periods/s':>10s} {'periods':>8s} {'wall s':>7s} {'decision us':>12s}")
    out = {}
    for label, kw in (("APF+VO (lam 0.5)", {"lam": 0.5}), ("DWA (BARN's)", {})):
        controller = "apf" if "lam" in kw else "dwa"
        t0 = time.perf_counter()
        res = drive_rollout(worlds, controller, guide="plan", max_periods=periods, record_paths=False, **kw)
        wall = time.perf_counter() - t0
        n = int(res.steps.sum())
        out[label] = n / wall
        print(
            f"{label:24s} {n / wall:10.0f} {n:8d} {wall:7.2f} {1e6 * float(np.mean(res.decision_time)):12.1f}"
        )
    apf, dwa = out.values()
    print(f"APF / DWA periods/s = {apf / dwa:.2f}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="barn-train", help="the envs' scenario (default barn-train)")
    p.add_argument("--num-envs", type=int, default=1024, help="robots of the native vector env")
    p.add_argument("--seconds", type=float, default=2.0, help="seconds per measurement")
    p.add_argument("--rounds", type=int, default=3, help="alternating rounds (the median reported)")
    p.add_argument("--rows", type=int, default=64, help="rows of the core rollout (0: skip it)")
    p.add_argument("--periods", type=int, default=200, help="the core rollout's budget in periods")
    add_pin_argument(p)
    args = p.parse_args(argv)
    for name, lo, hi in (
        ("num_envs", 1, 65536),
        ("rounds", 1, 100),
        ("rows", 0, 4096),
        ("periods", 1, 10**5),
    ):
        v = getattr(args, name)
        if not lo <= v <= hi:
            raise SystemExit(f"--{name.replace('_', '-')} must lie in [{lo}, {hi}], got {v}")
    if not 0.0 < args.seconds <= 600.0:
        raise SystemExit(f"--seconds must lie in (0, 600], got {args.seconds}")
    if args.pin:
        pin_one_core()
    import numba  # noqa: PLC0415

    print(machine(load=True, numba=numba.__version__))
    common = dict(scenario=args.scenario, guide="global-path", diameter=0.43)
    print(f"envs: {common}, the 90-beam lidar; random actions")
    n = args.num_envs
    vec = {k: gym.make_vec(ID, num_envs=n, vectorization_mode="vector_entry_point", **common, **kw)
           for k, kw in VARIANTS.items()}  # fmt: skip
    single = {k: gym.make(ID, **common, **kw) for k, kw in VARIANTS.items()}
    clocks = {k: DecisionClock(env) for k, env in vec.items()}
    # warm-up (the compiled kernels' first calls)
    for k in VARIANTS:
        with _core_dwa(k == NUMPY):
            rate_vec(vec[k], 0.01, seed=99)
            rate_single(single[k], 0.01, seed=99)
    for c in clocks.values():
        c.seconds, c.robots = 0.0, 0
    vec_wall = dict.fromkeys(VARIANTS, 0.0)  # the native env's measured seconds, for the controller's share
    rv: dict[str, list[float]] = {k: [] for k in VARIANTS}
    rs: dict[str, list[float]] = {k: [] for k in VARIANTS}
    for r in range(args.rounds):
        for k in VARIANTS:
            with _core_dwa(k == NUMPY):
                t0 = time.perf_counter()
                rv[k].append(rate_vec(vec[k], args.seconds, seed=r))
                vec_wall[k] += time.perf_counter() - t0
                rs[k].append(rate_single(single[k], args.seconds, seed=r))
    base_v = statistics.median(rv["holonomic APF+VO"])
    base_s = statistics.median(rs["holonomic APF+VO"])
    print(
        f"\nsteps/s (median of {args.rounds} rounds of {args.seconds:g} s) and the ratio to the holonomic env"
    )
    print(
        f"{'robot, controller':28s} {f'native vector ({n})':>20s} {'ratio':>6s} "
        f"{'single env':>11s} {'ratio':>6s}"
    )
    for k in VARIANTS:
        v, s = statistics.median(rv[k]), statistics.median(rs[k])
        print(f"{k:28s} {v:20.0f} {v / base_v:6.3f} {s:11.0f} {s / base_s:6.3f}")
    apf = clocks["holonomic APF+VO"].per_decision
    print(
        f"\ncontroller's cost per decision in the native vector env ({n} robots), and the ratio to the APF's"
    )
    print(f"{'robot, controller':28s} {'us/decision':>12s} {'x APF':>7s} {'share of a step':>16s}")
    for k in VARIANTS:
        c = clocks[k]
        share = c.seconds / vec_wall[k]
        print(f"{k:28s} {1e6 * c.per_decision:12.2f} {c.per_decision / apf:7.2f} {share:16.0%}")
    print("(holonomic: the APF's direction; diff-drive: the command and the period's integration)")
    for env in [*vec.values(), *single.values()]:
        env.close()
    if args.rows:
        core_rollouts(args.rows, args.periods, seed=0)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
