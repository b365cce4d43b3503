"""Learned λ designs over training seeds against the best static λ; writes docs/results/rl-summary.json.

    python scripts/rl_experiment.py static   --scenario random          # the two static λ (item 1)
    python scripts/rl_experiment.py train    --scenario random --timesteps 500000 [--designs a,b]
    python scripts/rl_experiment.py evaluate --scenario random          # validation + held-out seeds
    python scripts/rl_experiment.py amortised-train                     # SAC on LambdaTuning-v0, per seed
    python scripts/rl_experiment.py amortised-evaluate                  # regret on held-out robots
    python scripts/rl_experiment.py summary  --write-docs               # rl-summary.json, docs/rl.md tables
        [--extra-root runs/experiment-1M --extra-timesteps 1000000]      # + another budget's random runs

Runs go to ``--root`` (default ``runs/experiment``); every step resumes what an interrupted session
left (training from the newest checkpoint). The logic is :mod:`vo_gym.agents.experiment`.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    from vo_gym.agents import experiment as ex

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "step", choices=["static", "train", "evaluate", "amortised-train", "amortised-evaluate", "summary"]
    )
    p.add_argument("--root", default="runs/experiment")
    p.add_argument("--scenario", default="random", choices=list(ex.SCENARIOS))
    p.add_argument(
        "--designs", default=",".join(ex.DESIGNS), help="comma-separated, of " + ", ".join(ex.DESIGNS)
    )
    p.add_argument("--seeds", default="0,1000,2000", help="training seeds, comma-separated")
    p.add_argument("--timesteps", type=int, default=500_000)
    p.add_argument("--valid", type=int, default=100, help="validation seeds")
    p.add_argument("--test", type=int, default=200, help="held-out seeds")
    p.add_argument("--static-seeds", type=int, default=100)
    p.add_argument("--vec-env", default="native", choices=["native", "dummy", "subproc"])
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--out", default="docs/results/rl-summary.json")
    p.add_argument("--episodes-dir", default="docs/results/rl", help="per-seed episode CSVs (summary step)")
    p.add_argument(
        "--extra-root", default=None, help="summary: append the runs of another budget (its --root)"
    )
    p.add_argument("--extra-timesteps", type=int, default=None, help="summary: the budget of --extra-root")
    p.add_argument("--write-docs", nargs="?", const="docs/rl.md", default=None, metavar="RL_MD")
    a = p.parse_args(argv)
    try:
        seeds = tuple(int(x) for x in a.seeds.split(",") if x.strip())
    except ValueError:
        p.error(f"--seeds must be comma-separated whole numbers, got {a.seeds!r}")
    designs = [d for d in a.designs.split(",") if d]
    try:
        exp = ex.Experiment(
            root=Path(a.root),
            train_seeds=seeds,
            timesteps=a.timesteps,
            n_valid=a.valid,
            n_test=a.test,
            static_seeds=a.static_seeds,
            vec_env=a.vec_env,
            overrides=tuple(a.overrides),
        )
        for d in designs:
            ex.run_dir(exp, d, a.scenario, seeds[0])  # checks the names
        if a.step == "static":
            st = ex.measure_static(exp, a.scenario)
            print(json.dumps({k: st[k]["lambda"] for k in ("harness", "env_grid")}))
        elif a.step == "train":
            ex.train_runs(exp, designs, a.scenario, workers=a.workers)
        elif a.step == "amortised-train":
            ex.train_amortised(exp, workers=a.workers)
        elif a.step == "amortised-evaluate":
            ex.evaluate_amortised_runs(exp, workers=a.workers)
        elif a.step == "evaluate":
            ex.evaluate_runs(exp, designs, a.scenario, workers=a.workers)
        else:
            from vo_gym.core.io import write_text_atomic

            summary = ex.build_summary(exp, designs)
            if a.extra_root:
                other = ex.Experiment(
                    root=Path(a.extra_root),
                    train_seeds=seeds,
                    timesteps=a.extra_timesteps or a.timesteps,
                    n_valid=a.valid,
                    n_test=a.test,
                    static_seeds=a.static_seeds,
                    vec_env=a.vec_env,
                    overrides=tuple(a.overrides),
                )
                extra = ex.build_summary(other, designs)
                summary = ex.merge_summaries(summary, extra)
                if a.episodes_dir:
                    ex.copy_episodes(other, a.episodes_dir, designs)
            ex.check_summary(summary)
            write_text_atomic(a.out, json.dumps(summary, indent=1) + "\n")
            print(f"wrote {a.out}")
            if a.episodes_dir:
                ex.copy_episodes(exp, a.episodes_dir, designs)
            if a.write_docs:
                ex.write_docs(summary, a.write_docs)
                print(f"wrote the tables of {a.write_docs}")
            print(ex.summary_tables(summary))
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
