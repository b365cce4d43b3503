"""The differential-drive robot under each controller on the env's generated scenes (docs/barn.md, "On random
and moving scenes"): the native vector env of ``vo_gym/VirtualObstacle-v0`` (``robot_model="diff-drive"``,
BARN's Jackal limits at 20 Hz, a disc of 0.43 m) over held-out seeds, one episode per seed, for each of
the classic APF, APF with the virtual obstacle at the paper's lam (and the lam and gains tuned on
barn-train, ``--tuned``), DWA with BARN's parameters (and tuned), straight to the goal (see :func:`rows`).
Moving obstacles need the pymunk world, which the env has.

Prints, per scene kind and row, the success, collision and timeout rates (Wilson 95 % intervals), the mean
time of the successful episodes (seconds: periods x 0.05 s), their mean F, and the env's steps/s; writes
the JSON (``--out``, atomically).

    python scripts/compare_scenes.py --episodes 200 --seed 100000 \\
        --tuned docs/results/barn/dd-tuned-apf-direct.json \\
        --tuned docs/results/barn/dd-tuned-dwa-global-path.json --out docs/results/compare-scenes.json
"""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any

import gymnasium as gym
import numpy as np

import vo_gym  # noqa: F401  (registers the envs)
from vo_gym.agents.benchmarks.barn import DriveController, read_tuned
from vo_gym.agents.stats import mean_ci, rate_ci
from vo_gym.core.io import write_text_atomic
from vo_gym.core.paper import PAPER_LAMBDA

#: the success radius on generated scenes: nav2's goal tolerance, as on the maps (docs/barn.md)
GOAL_RADIUS = 0.25
#: the disc: BARN's Jackal, its body's width, and the margin of BARN's table
DIAMETER, MARGIN = 0.43, 0.05


def rows(tuned: list[DriveController]) -> list[dict[str, Any]]:
    """The rows: name, controller kind, mode and the env's options. Every row goes straight to the goal
    (DWA with the goal as its local goal and the straight line as its path): the env refuses a reset whose
    global path does not exist, and random scenes for a 0.43 m disc include such seeds; moving obstacles
    have none. The tuned APF is the one tuned straight to the goal; DWA's weights were tuned along the
    global path (the only DWA tuning)."""
    out = [
        {"name": "classic-apf", "controller": "apf", "env": {"virtual_obstacle": False}},
        {"name": "apf-vo-paper", "controller": "apf-vo", "env": {"lam": PAPER_LAMBDA}},
        {"name": "dwa-barn", "controller": "dwa", "env": {"controller": "dwa"}},
    ]
    for c in tuned:
        if c.controller == "dwa":
            out.append(
                {"name": c.name, "controller": "dwa", "env": {"controller": "dwa", "dwa": dict(c.dwa)}}
            )
        elif c.mode == "direct":
            field = {k: v for k, v in (("eta", c.eta), ("rho0", c.rho0)) if v is not None}
            env: dict[str, Any] = {"lam": c.lam, **({"field": field} if field else {})}
            if c.gain is not None:
                env["tracking"] = {"gain": c.gain}
            out.append({"name": c.name, "controller": "apf-vo", "env": env})
    for r in out:
        r["mode"] = "direct"
    return out


def run_row(kind: str, row: dict[str, Any], episodes: int, seed: int) -> dict[str, Any]:
    """One episode per seed ``seed .. seed + episodes - 1`` in the native vector env: the first episode of
    each robot, to its end."""
    kw = dict(row["env"])
    env = gym.make_vec(
        "vo_gym/VirtualObstacle-v0", num_envs=episodes, vectorization_mode="vector_entry_point",
        scenario=kind, robot_model="diff-drive", diameter=DIAMETER, margin=MARGIN, goal_radius=GOAL_RADIUS,
        **kw,
    )  # fmt: skip
    t0 = time.perf_counter()
    env.reset(seed=seed)
    action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    done = np.zeros(episodes, dtype=bool)
    keep: dict[str, np.ndarray] = {}
    steps = 0
    while not done.all():
        _, _, term, trunc, info = env.step(action)
        steps += episodes
        end = (term | trunc) & ~done
        for k in ("reached", "collided", "time", "fitness", "min_safe", "steps"):
            keep.setdefault(k, np.zeros(episodes, dtype=np.asarray(info[k]).dtype))
            keep[k][end] = np.asarray(info[k])[end]
        done |= end
    seconds = time.perf_counter() - t0
    env.close()
    n = episodes
    ok = keep["reached"] & ~keep["collided"]
    coll = keep["collided"]
    tout = ~ok & ~coll
    times = keep["time"][ok].tolist()
    fs = [f for f in keep["fitness"][ok].tolist() if math.isfinite(f)]

    def rate(mask: np.ndarray) -> dict[str, Any]:
        k = int(mask.sum())
        _, lo, hi = rate_ci(k, n)
        return {"rate": k / n, "ci": [lo, hi]}

    def mean(v: list[float]) -> dict[str, Any] | None:
        if not v:
            return None
        m, lo, hi = mean_ci(v, seed=0)
        return {"mean": m, "ci": [lo, hi]}

    return {
        "scene": kind, "name": row["name"], "controller": row["controller"], "mode": row["mode"],
        "robot": "diff-drive", "env": row["env"], "episodes": n, "seeds": [seed, seed + n - 1],
        "success": rate(ok), "collision": rate(coll), "timeout": rate(tout), "time": mean(times),
        "F": mean(fs), "steps_per_s": steps / seconds, "seconds": round(seconds, 3),
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed", type=int, default=100_000, help="the first held-out seed")
    ap.add_argument(
        "--tuned", action="append", default=[], help="a vo-gym tune --robot diff-drive --json file"
    )
    ap.add_argument("--scenes", default="random,moving")
    ap.add_argument("--out", help="the JSON of every row")
    args = ap.parse_args()
    if not 1 <= args.episodes <= 10_000:
        raise SystemExit(f"--episodes must be in 1..10000, got {args.episodes}")
    tuned = [read_tuned(p) for p in args.tuned]
    for c in tuned:
        if not isinstance(c, DriveController):
            raise SystemExit(f"{c.source}: not tuned for the diff-drive robot")
    # compile DWA's kernel (numba) before anything is timed
    run_row(
        "random",
        {"name": "warm-up", "controller": "dwa", "mode": "direct", "env": {"controller": "dwa"}},
        1,
        0,
    )
    t0 = time.perf_counter()
    results = []
    for kind in args.scenes.split(","):
        for row in rows(tuned):
            r = run_row(kind, row, args.episodes, args.seed)
            results.append(r)
            t = r["time"]["mean"] if r["time"] else float("nan")
            f = r["F"]["mean"] if r["F"] else float("nan")
            s, c, o = (r[k]["rate"] for k in ("success", "collision", "timeout"))
            sci = r["success"]["ci"]
            print(f"{kind:7s} {r['name']:19s} {r['mode']:12s} success {s:.3f} [{sci[0]:.3f}, {sci[1]:.3f}] "
                  f"collision {c:.3f} timeout {o:.3f} time {t:6.2f} s  F {f:.4f}  "
                  f"{r['steps_per_s']:8.0f} steps/s  {r['seconds']:.1f} s", flush=True)  # fmt: skip
    total = time.perf_counter() - t0
    print(f"seconds {total:.1f}")
    if args.out:
        doc = {
            "what": "the diff-drive robot (BARN's Jackal limits, 20 Hz, a disc of 0.43 m, margin 0.05 m) in "
            "the native vector env, one episode per held-out seed, straight to the goal",
            "goal_radius": GOAL_RADIUS, "diameter": DIAMETER, "margin": MARGIN, "tuned": args.tuned,
            "rows": results,
            "seconds": round(total, 1),
            "command": "python scripts/compare_scenes.py " + " ".join(
                [f"--episodes {args.episodes}", f"--seed {args.seed}"] + [f"--tuned {p}" for p in args.tuned]
                + [f"--out {args.out}"]),
        }  # fmt: skip
        write_text_atomic(args.out, json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
