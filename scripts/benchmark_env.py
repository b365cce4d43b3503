"""Steps per second of ``vo_gym/VirtualObstacle-v0``, single and vectorised, beside Gymnasium's CartPole, in
one run.

Printed side by side (each measured in alternating rounds, the median reported, random actions,
episodes reset as they end, resets included as in training):

- the native vector env (``gym.make_vec(..., vectorization_mode="vector_entry_point")``) at ``--num-envs``
  (1,024) robots on random scenarios (10 obstacles, the 90-beam lidar; ``--scenario moving``: half of them
  moving; ``--scenario barn``: BARN's 250 training worlds, one drawn per episode, 181 to 365 cylinders each,
  sensed through their index, and then, in the same rounds, the native env on random scenes and on BARN's
  worlds as before the index (each cylinder its own obstacle), for the ratios), against Gymnasium's
  ``CartPoleVectorEnv`` at the same size, ``SyncVectorEnv`` of the single env (``--sync-envs`` envs, 64 by
  default: its rate hardly depends on the count) and ``AsyncVectorEnv`` (``--async-envs`` worker processes, 2
  by default);
- the single env through ``gym.make`` against ``CartPole-v1`` through ``gym.make``.

``--split`` also profiles where the time of a step goes (cProfile, after a warm-up past the first episodes;
the shares are scaled to the measured rate; cProfile inflates the parts made of many Python calls, pymunk's in
particular). Everything runs in one process on one thread (``--pin`` also pins it to one core).

    python scripts/benchmark_env.py                      # about a minute
    python scripts/benchmark_env.py --rounds 3 --seconds 1 --split
    python scripts/benchmark_env.py --rounds 3 --seconds 1 --split --scenario moving
    python scripts/benchmark_env.py --rounds 3 --seconds 1 --split --scenario barn   # BARN / random
    python scripts/benchmark_env.py --scenario barn --cpu-time --pin   # the same in CPU time, on one core
    git show 10c884c:vo_gym/sim/sensing.py > /tmp/sensing_before.py   # the lidar before the per-robot kernels
    python scripts/benchmark_env.py --compare-sensing /tmp/sensing_before.py
    git show d146d7c:vo_gym/sim/sensing.py > /tmp/sensing_before.py   # the indexed kernel, before
    python scripts/benchmark_env.py --compare-sensing /tmp/sensing_before.py   # (also: sense_indexed)
    mkdir -p /tmp/gen_before && for f in generators scenarios; do
        git show 10c884c:vo_gym/core/$f.py > /tmp/gen_before/$f.py; done    # before the block draws
    python scripts/benchmark_env.py --compare-generator /tmp/gen_before
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import cProfile  # noqa: E402
import pstats  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import _rates  # noqa: E402
import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
from _bench import add_pin_argument, pin_one_core  # noqa: E402

import vo_gym  # noqa: E402,F401  (registers the envs)
from vo_gym.core import generators, scenarios  # noqa: E402
from vo_gym.core.generators import random_scenario  # noqa: E402
from vo_gym.sim import sensing  # noqa: E402

ID = "vo_gym/VirtualObstacle-v0"


#: the clock of the rates: wall-clock time (``--against`` takes the CPU time of its processes instead)
CLOCK = time.perf_counter


def rate(env: gym.Env, seconds: float, seed: int) -> float:
    """Steps per second of a single ``env`` over about ``seconds`` of random actions."""
    return _rates.rate(env, seconds, seed, 1024, CLOCK)


def rate_vec(env: gym.vector.VectorEnv, seconds: float, seed: int) -> float:
    """Steps per second (sub-env steps) of a vector ``env``, which resets its sub-envs itself."""
    return _rates.rate_vec(env, seconds, seed, 16, CLOCK)


def _groups(stats: pstats.Stats, groups: dict[str, tuple[str, ...]], total: str) -> dict[str, float]:
    """Cumulative time of the functions in each group, as shares of ``total``'s.

    A function is ``"file.py:name"`` (every call), ``"file.py:name<file.py:caller"`` (the calls from
    ``caller``); a leading ``-`` subtracts it (to keep the groups apart).
    """
    cum: dict[str, float] = {}
    for (path, _, name), row in stats.stats.items():  # type: ignore[attr-defined]
        key = f"{os.path.basename(path)}:{name}"
        cum[key] = cum.get(key, 0.0) + row[3]
        for (cpath, _, cname), crow in row[4].items():
            by = f"{key}<{os.path.basename(cpath)}:{cname}"
            cum[by] = cum.get(by, 0.0) + crow[3]
    whole = cum.get(total, 0.0) or 1.0

    def value(f: str) -> float:
        return -cum.get(f[1:], 0.0) if f.startswith("-") else cum.get(f, 0.0)

    return {g: sum(value(f) for f in fns) / whole for g, fns in groups.items()}


def split(make, loop, groups, measured: float, per_call: int, label: str) -> None:
    """Profile ``loop(env, actions)``; print each group's share of a step (µs at the measured rate)."""
    env = make()
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(max(loop.calls, loop.warmup))]
    loop(env, actions[: loop.warmup])  # past the first episodes: the steady state of autoresets
    prof = cProfile.Profile()
    prof.enable()
    loop(env, actions[: loop.calls])
    prof.disable()
    env.close()
    shares = _groups(pstats.Stats(prof), groups, f"benchmark_env.py:{loop.__name__}")
    us = 1e6 * per_call / measured
    print(f"\nwhere the time of a step goes: {label} ({us:.1f} us per call at the measured rate)")
    for g, s in shares.items():
        print(f"  {g:42s} {100 * s:5.1f} %  {s * us:9.1f} us")
    rest = max(0.0, 1.0 - sum(shares.values()))
    print(f"  {'other (bookkeeping, wrappers, loop)':42s} {100 * rest:5.1f} %  {rest * us:9.1f} us")


def _run_single(env, actions) -> None:
    for a in actions:
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()


def _run_vec(env, actions) -> None:
    for a in actions:
        env.step(a)


_run_single.calls, _run_single.warmup = 3000, 0  # type: ignore[attr-defined]
_run_vec.calls, _run_vec.warmup = 60, 150  # type: ignore[attr-defined]


def _lidar_states(count: int, n_obstacles: int, seed: int = 0) -> list[tuple]:
    """Robots at random free points of random scenarios: ``(px, py, cx, cy, radii, bounds)``."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        sc = random_scenario(rng, n_obstacles)
        p = rng.uniform(-2.7, 2.7, 2)
        if sc.n_obstacles and (np.hypot(*(sc.centers - p).T) - sc.radii).min() <= 0.2:
            continue
        out.append(
            (
                float(p[0]),
                float(p[1]),
                sc.centers[:, 0].tolist(),
                sc.centers[:, 1].tolist(),
                sc.radii.tolist(),
                sc.bounds,
            )
        )
    return out


def lidar_per_call(module, states, repeats: int = 5) -> float:
    """Microseconds of ``exact_geometry`` + ``wall_ranges`` + ``sense`` (one robot) of ``module``'s Lidar, the
    best of ``repeats``."""
    lidar = module.Lidar(90, 4.0)
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        for px, py, cx, cy, r, b in states:
            lidar.set_walls(b)
            ex, ey, dist, rho = module.exact_geometry(px, py, cx, cy, r)
            lidar.sense(ex, ey, dist, rho, r, lidar.wall_ranges(px, py))
        best = min(best, (time.perf_counter() - t) / len(states))
    return 1e6 * best


def sense_robot_per_call(module, states, repeats: int = 5) -> float:
    """Microseconds of ``Lidar.sense_robot`` (one robot: geometry, walls, scan), the best of ``repeats``."""
    lidar = module.Lidar(90, 4.0)
    cases = [
        (px, py, np.ascontiguousarray([cx, cy], dtype=np.float64), np.array(r), b)
        for px, py, cx, cy, r, b in states
    ]
    obs = np.empty(94, dtype=np.float32)
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        for px, py, cxy, r, b in cases:
            lidar.set_walls(b)
            lidar.sense_robot(px, py, cxy, r, obs)
        best = min(best, (time.perf_counter() - t) / len(cases))
    return 1e6 * best


def lidar_batch_per_call(module, states, repeats: int = 20) -> float:
    """Microseconds of ``wall_ranges_batch`` + ``scan_batch`` of ``module``'s Lidar on all ``states`` at
    once (padded to the most obstacles), the best of ``repeats``."""
    lidar = module.Lidar(90, 4.0)
    n = max(len(st[4]) for st in states)
    px = np.array([st[0] for st in states])
    py = np.array([st[1] for st in states])
    cx, cy, radii = np.zeros((len(states), n)), np.zeros((len(states), n)), np.zeros((len(states), n))
    pad = np.full((len(states), n), np.inf)
    for i, st in enumerate(states):
        k = len(st[4])
        cx[i, :k], cy[i, :k], radii[i, :k], pad[i, :k] = st[2], st[3], st[4], 0.0
    bounds = np.array([st[5] for st in states], dtype=np.float64)
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        ex, ey, dist, rho = module.exact_geometry_batch(px, py, cx, cy, radii)
        rho = rho + pad
        lidar.scan_batch(ex, ey, dist, rho, radii, lidar.wall_ranges_batch(px, py, bounds))
        best = min(best, time.perf_counter() - t)
    return 1e6 * best


def compare_sensing(path: str, n_obstacles: int) -> None:
    """The lidar of this tree against the sensing module in ``path`` (e.g. an older version): one robot
    at a time, and a batch of 1,024 robots (if that module has the batch calls)."""
    other = _load(path, "_other_sensing")
    states = _lidar_states(200, n_obstacles)
    lidar_per_call(sensing, states, repeats=1), lidar_per_call(other, states, repeats=1)  # compile, warm up
    here, there = lidar_per_call(sensing, states), lidar_per_call(other, states)
    print(
        f"\nlidar, one robot (exact_geometry + wall_ranges + sense, 90 beams, {n_obstacles} obstacles, 200 "
        "states, best of 5):"
    )
    print(f"  this tree  {here:8.1f} us per call")
    print(f"  {path}  {there:8.1f} us per call   ({there / here:.1f} x this tree's time)")
    if hasattr(sensing.Lidar, "sense_robot"):
        sense_robot_per_call(sensing, states, repeats=1)  # warm up
        robot = sense_robot_per_call(sensing, states)
        print(
            f"  this tree's Lidar.sense_robot (geometry, walls and scan in one call, as the env runs it) "
            f"{robot:8.1f} us per call   ({there / robot:.1f} x faster than {path}'s three calls)"
        )
    if all(hasattr(other, f) for f in ("exact_geometry_batch",)) and hasattr(other.Lidar, "scan_batch"):
        batch = _lidar_states(1024, n_obstacles, seed=1)
        lidar_batch_per_call(sensing, batch, 1), lidar_batch_per_call(other, batch, 1)
        here, there = lidar_batch_per_call(sensing, batch), lidar_batch_per_call(other, batch)
        print(
            "lidar, 1,024 robots at once (exact_geometry_batch + wall_ranges_batch + scan_batch, best of 20):"
        )
        print(f"  this tree  {here:8.1f} us per call")
        print(f"  {path}  {there:8.1f} us per call   ({there / here:.1f} x this tree's time)")
    if hasattr(other, "sense_indexed"):
        compare_indexed(other, path)


#: the scenarios of the indexed kernel's comparison: BARN's training worlds (no walls: the early exit never
#: comes) and a map (walls: it does)
INDEXED_SCENARIOS = ("barn-train", "map:depot")


def _indexed_outputs(module, env, robots: np.ndarray) -> tuple[np.ndarray, ...]:
    """``module.sense_indexed`` on the robots of the native vector env ``env`` as it senses them (the env's
    arrays, in place), and a copy of what it wrote: the scans, the controller's rows and ``safe``."""
    cfg = env.config
    module.sense_indexed(
        env._atlas, robots, env._islot, env.px, env.py, env.bounds, env._rho0, cfg.sensing == "exact",
        env.lidar, env.ranges, env.safe, env.c_rho, env.c_ux, env.c_uy, env._rows_n,
    )  # fmt: skip
    return tuple(a.copy() for a in (env.ranges, env.c_rho, env.c_ux, env.c_uy, env.safe, env._rows_n))


def compare_indexed(other, path: str, n: int = 1024, rounds: int = 15, calls: int = 10) -> None:
    """The indexed kernel (:func:`vo_gym.sim.sensing.sense_indexed`) of this tree against ``other``'s, on
    ``n`` robots of the native vector env after 40 random steps: whether both write the same scans, rows and
    ``safe`` (bit for bit), and the best time of a call in ``rounds`` alternating rounds of ``calls`` calls
    (CPU time of this thread)."""
    print(f"\nindexed sensing (sense_indexed), {n} robots after 40 random steps, best of {rounds} rounds:")
    for name in INDEXED_SCENARIOS:
        vec = gym.make_vec(ID, num_envs=n, vectorization_mode="vector_entry_point", scenario=name)
        env = vec.unwrapped
        vec.reset(seed=0)
        vec.action_space.seed(0)
        for _ in range(40):
            vec.step(vec.action_space.sample())
        ids = np.arange(n)
        robots = ids[np.argsort(env._islot[ids], kind="stable")]
        same = all(
            np.array_equal(a, b)
            for a, b in zip(_indexed_outputs(sensing, env, robots), _indexed_outputs(other, env, robots))
        )
        best = {"here": np.inf, "there": np.inf}
        for _ in range(rounds):
            for key, module in (("here", sensing), ("there", other)):
                t = time.thread_time()
                for _ in range(calls):
                    _indexed_outputs(module, env, robots)
                best[key] = min(best[key], (time.thread_time() - t) / calls)
        print(f"  {name}: the same outputs: {same}")
        print(f"    this tree  {1e3 * best['here']:8.3f} ms per call")
        print(
            f"    {path}  {1e3 * best['there']:8.3f} ms per call   (this tree takes "
            f"{best['here'] / best['there']:.3f} x its time)"
        )
        vec.close()


def _load(path: str, name: str):
    """The module in the file ``path``, imported as ``name``."""
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"cannot load {path!r}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


#: the native env on BARN's worlds as it was before the index: every cylinder its own obstacle, every circle
#: in the per-obstacle arrays, the per-circle kernels
NO_INDEX = "VirtualObstacle-v0 native vector env, as before the index (per-circle arrays)"


def ungrouped_barn_train() -> list[scenarios.Scenario]:
    """BARN's training worlds with each cylinder its own obstacle (no groups), as the envs had them before."""
    return [
        scenarios.Scenario(name=sc.name, start=sc.start, goal=sc.goal, centers=sc.centers, radii=sc.radii)
        for sc in scenarios.scenario_set("barn-train")
    ]


class _index_off:
    """With ``on``: the envs reset meanwhile keep every circle in their per-obstacle arrays (no index)."""

    def __init__(self, on: bool) -> None:
        self.on = on

    def __enter__(self) -> None:
        from vo_gym.sim import index

        self.saved = index.INDEX_MIN_CIRCLES
        if self.on:
            index.INDEX_MIN_CIRCLES = 10**9

    def __exit__(self, *exc) -> None:
        from vo_gym.sim import index

        index.INDEX_MIN_CIRCLES = self.saved


def what_the_laser_sees(env, robots: int = 256) -> tuple[float, float, float]:
    """The mean number of circles of a native vector env's robots' scenarios, of those within the laser's
    range and of those some beam sees (the per-circle functions over every circle), over ``robots`` robots."""
    from vo_gym.sim.sensing import exact_geometry_batch

    lidar = env.lidar
    counts = []
    for i in range(min(robots, env.num_envs)):
        sc = env.scenarios[i]
        c, r = sc.centers, sc.radii
        px, py = np.array([env.px[i]]), np.array([env.py[i]])
        ex, ey, dist, rho = exact_geometry_batch(px, py, c[None, :, 0], c[None, :, 1], r[None])
        b = np.array([sc.bounds or (-np.inf, -np.inf, np.inf, np.inf)], dtype=float)
        _, _, beam = lidar.scan_batch(ex, ey, dist, rho, r[None], lidar.wall_ranges_batch(px, py, b))
        counts.append((len(r), int((rho < lidar.max_range).sum()), int((beam >= 0).sum())))
    return tuple(np.mean(counts, axis=0).tolist())


def pymunk_index(rounds: int) -> None:
    """The pymunk world on scenarios of many circles: building its space (a static circle per circle) and one
    physics step of the robot moving among them, with pymunk's default bounding-box tree and with spatial
    hashes (``Space.use_spatial_hash(dim, count)``), the best of ``rounds``."""
    import pymunk

    from vo_gym.core.config import RobotConfig
    from vo_gym.core.scenarios import get_scenario
    from vo_gym.sim.world import World

    hashes = [None, (0.1, 1_000), (0.5, 10_000), (0.05, 100_000)]
    print("\npymunk with many static circles (build the space, one physics step), best of", rounds)
    for name in ("barn:17", "map:depot", "map:warehouse"):
        sc = get_scenario(name)
        for h in hashes:
            build, step = [], []
            for _ in range(rounds):
                t = time.perf_counter()
                if h is None:
                    world = World(sc, RobotConfig())
                else:  # the same shapes in a space with a spatial hash
                    world = World.__new__(World)
                    space = pymunk.Space()
                    space.use_spatial_hash(*h)
                    static = space.static_body
                    space.add(
                        *[
                            pymunk.Circle(static, r, offset=(x, y))
                            for (x, y), r in zip(sc.centers, sc.radii, strict=True)
                        ]
                    )
                    body = pymunk.Body(1.0, float("inf"))
                    body.position = tuple(sc.start)
                    space.add(body, pymunk.Circle(body, 0.15))
                    world.space, world.body = space, body
                build.append(time.perf_counter() - t)
                world.body.velocity = (0.5, 0.5)
                t = time.perf_counter()
                for _ in range(200):
                    world.space.step(0.05)
                step.append((time.perf_counter() - t) / 200)
            what = (
                "bounding-box tree (default)" if h is None else f"spatial hash dim {h[0]} m, count {h[1]:,}"
            )
            print(
                f"  {name:14s} {sc.n_obstacles:6d} circles  {what:38s} build {1e3 * min(build):7.1f} ms"
                f"  step {1e6 * min(step):7.1f} us"
            )
            if h is None:  # what a new episode on the same obstacles costs instead: World.restart
                t = time.perf_counter()
                for _ in range(100):
                    world.restart(*sc.start)
                restart = 1e4 * (time.perf_counter() - t)
                print(f"  {'':14s} {'':6s}          World.restart instead of a build: {restart:.1f} us")


def compare_generator(folder: str, rounds: int, n_obstacles: int) -> None:
    """``random_scenario(rng, n_obstacles)`` and ``Scenario(...)`` of this tree against the ``generators.py``
    and ``scenarios.py`` in ``folder`` (e.g. older versions), alternating, the best of ``rounds`` rounds."""
    import timeit

    old_sc = _load(os.path.join(folder, "scenarios.py"), "_other_scenarios")
    old_gen = _load(os.path.join(folder, "generators.py"), "_other_generators")
    old_gen.Scenario = old_sc.Scenario  # the other generator with the other Scenario
    sc = generators.random_scenario(np.random.default_rng(1), n_obstacles)
    fields = dict(
        name="random",
        start=sc.start.copy(),
        goal=sc.goal.copy(),
        centers=sc.centers.copy(),
        radii=sc.radii.copy(),
        velocities=sc.velocities.copy(),
        bounds=sc.bounds,
        description=sc.description,
    )
    sides = {"this tree": (generators, scenarios), folder: (old_gen, old_sc)}
    best: dict[str, list[float]] = {
        f"{what}, {side}": [] for what in ("Scenario(...)", "random_scenario") for side in sides
    }
    for _ in range(rounds):
        for side, (gen, mod) in sides.items():
            rng = np.random.default_rng(0)
            best[f"Scenario(...), {side}"].append(
                min(timeit.repeat(lambda: mod.Scenario(**fields), number=2000, repeat=3)) / 2000
            )
            best[f"random_scenario, {side}"].append(
                min(timeit.repeat(lambda: gen.random_scenario(rng, n_obstacles), number=1000, repeat=3))
                / 1000
            )
    print(
        f"\nscenarios ({n_obstacles} obstacles), microseconds per call (best of {rounds} alternating rounds):"
    )
    for name, v in best.items():
        print(f"  {name:60s} {1e6 * min(v):8.1f} us")


def _rates_json(args: argparse.Namespace) -> int:
    """One round of :func:`against`: the two rates on random scenes (the process's CPU time, which what other
    processes take from the cores affects less than the wall clock), as JSON on stdout."""
    import json

    import vo_gym as package

    global CLOCK
    CLOCK = time.process_time
    kw = dict(scenario="random", n_obstacles=args.n_obstacles)
    native = gym.make_vec(ID, num_envs=args.num_envs, vectorization_mode="vector_entry_point", **kw)
    single = gym.make(ID, **kw)
    rate_vec(native, 0.5, seed=0), rate(single, 0.5, seed=0)  # warm up (compile, caches)
    out = {"native": rate_vec(native, args.seconds, 1), "single": rate(single, args.seconds, 1)}
    print(json.dumps({**out, "vo_gym": os.path.dirname(package.__file__)}))
    return 0


def against(args: argparse.Namespace) -> int:
    """The rates on random scenes of this tree's vo_gym and of the one ``args.against`` imports,
    alternating."""
    import json
    import subprocess
    import sys

    cmd = [__file__, "--rates-json", "--seconds", str(args.seconds), "--num-envs", str(args.num_envs)]
    cmd += ["--n-obstacles", str(args.n_obstacles)]
    got: dict[str, list[dict]] = {"this": [], "other": []}
    where = {}
    for _ in range(args.rounds):
        for side, python in (("other", args.against), ("this", sys.executable)):
            out = subprocess.run([python, *cmd], capture_output=True, text=True, check=True)
            row = json.loads(out.stdout.strip().splitlines()[-1])
            where[side] = row.pop("vo_gym")
            got[side].append(row)
    rounds = f"{args.rounds} alternating rounds of {args.seconds:g} s of CPU time"
    print(f"random scenes ({args.n_obstacles} obstacles), {rounds}:")
    for key, label in (
        ("native", f"native vector env ({args.num_envs})"),
        ("single", "single env (gym.make)"),
    ):
        med = {side: statistics.median(r[key] for r in rows) for side, rows in got.items()}
        runs = {side: ", ".join(f"{r[key]:.0f}" for r in rows) for side, rows in got.items()}
        print(f"  {label}: {where['other']}: {med['other']:.0f} [{runs['other']}]")
        ratio = med["this"] / med["other"]
        print(f"  {'':{len(label)}s}  {where['this']}: {med['this']:.0f} [{runs['this']}]  ({ratio:.3f} x)")
    return 0


#: the sizes of the measurement, each an option that must be > 0: name, type, default, help
SIZES = (
    ("seconds", float, 2.0, "seconds per env per round (default 2)"),
    ("rounds", int, 3, "alternating rounds (default 3)"),
    ("num_envs", int, 1024, "robots of the native vector env (default 1024)"),
    ("sync_envs", int, 64, "envs of the SyncVectorEnv (default 64)"),
)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for name, kind, default, text in SIZES:
        p.add_argument(f"--{name.replace('_', '-')}", type=kind, default=default, help=text)
    p.add_argument(
        "--async-envs",
        type=int,
        default=2,
        help="worker processes of the AsyncVectorEnv (default 2; 0: skip)",
    )
    p.add_argument(
        "--n-obstacles", type=int, default=10, help="obstacles of the random scenarios (default 10)"
    )
    p.add_argument(
        "--scenario",
        choices=("random", "moving", "barn"),
        default="random",
        help="the scenarios of every VirtualObstacle-v0 env: random (static obstacles, the default), moving "
        "(half of them moving) or barn (BARN's training worlds, barn-train; the native env on random scenes "
        "is then measured too, for the ratio)",
    )
    p.add_argument("--split", action="store_true", help="also profile where the time of a step goes")
    p.add_argument(
        "--compare-sensing",
        metavar="FILE",
        help="also compare the lidar, one robot and 1,024 at once, with the sensing module in FILE (e.g. an "
        "older vo_gym/sim/sensing.py from git show), and its indexed kernel if it has one",
    )
    p.add_argument(
        "--pymunk-index",
        action="store_true",
        help="also time the pymunk world on BARN's world 17 and two maps (up to 19,910 circles): building "
        "it and a physics step, with pymunk's bounding-box tree and with spatial hashes",
    )
    p.add_argument(
        "--compare-generator",
        metavar="DIR",
        help="also time random_scenario and Scenario against the generators.py and scenarios.py in DIR "
        "(e.g. older versions from git show)",
    )
    add_pin_argument(p, " (numpy runs on one anyway)")
    p.add_argument(
        "--against",
        metavar="PYTHON",
        help="instead: the native env (--num-envs robots) and the single env on random scenes, measured by "
        "this script in subprocesses of this interpreter and of PYTHON (another tree's venv, e.g. the main "
        "branch's), alternating, --rounds each: the speed of random scenes before and after a change",
    )
    p.add_argument(
        "--cpu-time",
        action="store_true",
        help="rates in the process's CPU time instead of the wall clock (the time other processes take from "
        "the cores does not count; on a shared machine the ratios vary less)",
    )
    p.add_argument("--rates-json", action="store_true", help=argparse.SUPPRESS)  # (one --against round)
    args = p.parse_args(argv)
    if args.cpu_time:
        global CLOCK
        CLOCK = time.process_time
    if args.rates_json:
        return _rates_json(args)
    if args.against:
        return against(args)
    if args.async_envs < 0:
        raise SystemExit(f"--async-envs must be >= 0, got {args.async_envs!r}")
    for name, *_ in SIZES:
        if not getattr(args, name) > 0:
            raise SystemExit(f"--{name.replace('_', '-')} must be > 0, got {getattr(args, name)!r}")
    if args.pin and (cpu := pin_one_core()) is not None:
        print(f"pinned to core {cpu}")

    barn = args.scenario == "barn"
    kw = dict(scenario="barn-train") if barn else dict(scenario=args.scenario, n_obstacles=args.n_obstacles)
    print(
        "scenario: barn-train (BARN's 250 training worlds, 181 to 365 cylinders)"
        if barn
        else f"scenario: {args.scenario} ({args.n_obstacles} obstacles)"
    )  # (the default 90-beam lidar everywhere)
    n = args.num_envs
    baseline = f"VirtualObstacle-v0 native vector env ({n}), random scenes ({args.n_obstacles} obstacles)"
    vec = {
        f"VirtualObstacle-v0 native vector env ({n})": gym.make_vec(
            ID, num_envs=n, vectorization_mode="vector_entry_point", **kw
        ),
        **(
            {
                baseline: gym.make_vec(
                    ID,
                    num_envs=n,
                    vectorization_mode="vector_entry_point",
                    scenario="random",
                    n_obstacles=args.n_obstacles,
                ),
                NO_INDEX: gym.make_vec(
                    ID, num_envs=n, vectorization_mode="vector_entry_point", scenario=ungrouped_barn_train()
                ),
            }
            if barn
            else {}
        ),
        f"CartPoleVectorEnv ({n})": gym.make_vec(
            "CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point"
        ),
        f"VirtualObstacle-v0 SyncVectorEnv ({args.sync_envs})": gym.make_vec(
            ID, num_envs=args.sync_envs, vectorization_mode="sync", **kw
        ),
    }
    if args.async_envs:
        vec[f"VirtualObstacle-v0 AsyncVectorEnv ({args.async_envs})"] = gym.make_vec(
            ID, num_envs=args.async_envs, vectorization_mode="async", **kw
        )
    single = {
        "VirtualObstacle-v0 gym.make": gym.make(ID, **kw),
        "CartPole-v1 gym.make": gym.make("CartPole-v1"),
    }
    rates: dict[str, list[float]] = {name: [] for name in [*vec, *single]}
    for k in range(args.rounds):
        for name, env in vec.items():
            with _index_off(name == NO_INDEX):
                rates[name].append(rate_vec(env, args.seconds, seed=k))
        for name, env in single.items():
            rates[name].append(rate(env, args.seconds, seed=k))
    med = {name: statistics.median(v) for name, v in rates.items()}
    width = max(len(s) for s in med)
    cart_vec = med[f"CartPoleVectorEnv ({n})"]
    cart = med["CartPole-v1 gym.make"]
    print(f"\n{'env':{width}s}  steps/s (median of {args.rounds})  [min .. max]            ratio")
    for name, v in med.items():
        ref = cart if "gym.make" in name else cart_vec
        what = "CartPole-v1" if "gym.make" in name else "CartPoleVectorEnv"
        spread = f"[{min(rates[name]):.0f} .. {max(rates[name]):.0f}]"
        print(f"{name:{width}s}  {v:12.0f}  {spread:>26s}  {v / ref:8.4f} x {what}")
    native = med[f"VirtualObstacle-v0 native vector env ({n})"]
    sync = med[f"VirtualObstacle-v0 SyncVectorEnv ({args.sync_envs})"]
    print(
        f"\nnative vector env: {native:.0f} steps/s (aim >= 200,000; target 1,000,000), {native / sync:.1f} "
        "x SyncVectorEnv"
    )
    print(
        f"single env / CartPole-v1 (gym.make) = {med['VirtualObstacle-v0 gym.make'] / cart:.3f} (aim >= "
        "0.15; target 0.25)"
    )
    if barn:
        print(
            f"native vector env, BARN's worlds / random scenes = {native / med[baseline]:.3f} "
            f"(issue 18's target >= 0.5); as before the index {med[NO_INDEX] / med[baseline]:.3f}"
        )
        # the ratio within each round (both measured one after the other): a drift of the machine's speed
        # between rounds, which moves both rates, cancels out of it
        per_round = [
            b / r for b, r in zip(rates[f"VirtualObstacle-v0 native vector env ({n})"], rates[baseline])
        ]
        print(
            f"  the same ratio round by round: median {statistics.median(per_round):.3f}, "
            f"[{min(per_round):.3f} .. {max(per_round):.3f}] over {len(per_round)} rounds"
        )
        for name in (f"VirtualObstacle-v0 native vector env ({n})", baseline):
            total, in_range, seen = what_the_laser_sees(vec[name].unwrapped)
            print(
                f"  {name}: per robot at the end of the run, {total:.0f} circles, {in_range:.0f} within the "
                f"laser's range, {seen:.1f} seen"
            )
    for env in [*vec.values(), *single.values()]:
        env.close()

    if args.compare_sensing:
        compare_sensing(args.compare_sensing, args.n_obstacles)
    if args.compare_generator:
        compare_generator(args.compare_generator, args.rounds, args.n_obstacles)
    if args.pymunk_index:
        pymunk_index(args.rounds)
    if args.split:
        split(
            lambda: gym.make(ID, **kw),
            _run_single,
            {
                "world step (pymunk, World.move_to)": ("world.py:move_to",),
                "sensing (geometry, walls, scan: _sense)": ("virtual_obstacle.py:_sense",),
                "controller (Controller.direction)": ("world.py:direction",),
                "fitness (FitnessTracker.add)": ("fitness.py:add",),
                "observation": ("virtual_obstacle.py:_observation",),
                "info dict": ("virtual_obstacle.py:_info",),
                "reset (scenario, world)": ("virtual_obstacle.py:reset",),
            },
            med["VirtualObstacle-v0 gym.make"],
            1,
            "single env, gym.make",
        )
        split(
            lambda: gym.make_vec(ID, num_envs=n, vectorization_mode="vector_entry_point", **kw),
            _run_vec,
            {
                "lidar (walls, scan, directions: sense_batch)": (
                    "sensing.py:sense_batch",
                    "sensing.py:wall_ranges_batch",
                    "sensing.py:scan_batch",
                    "sensing.py:directions",
                ),
                "sensing through the index (sense_indexed)": ("sensing.py:sense_indexed",),
                "geometry (exact_geometry_batch)": ("sensing.py:exact_geometry_batch",),
                "controller (direction_xy)": ("vector.py:_direction",),
                "contacts (swept check + pymunk)": ("vector.py:_maybe_contact", "vector.py:_pymunk_move"),
                "obstacle motion": ("vector.py:_centers",),
                "fitness (turn, window terms)": ("vector.py:_add_points",),
                "paths (_append_points)": ("vector.py:_append_points<vector.py:step",),
                "observation": ("vector.py:_observations",),
                "info dicts (and the ended paths)": ("vector.py:_infos",),
                "autoreset: new scenarios (core generator)": ("config.py:draw_scenario",),
                "autoreset: the rest (checks, arrays; not its sensing)": (
                    "vector.py:_reset_ids",
                    "-config.py:draw_scenario",
                    "-vector.py:_sense<vector.py:_reset_ids",
                ),
            },
            native,
            n,
            f"native vector env, {n} robots",
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
