"""``vo-gym rl-experiment STEP``: the learned λ designs over training seeds against the best static λ.

The steps (``static``, ``train``, ``evaluate``, ``amortised-train``, ``amortised-evaluate``,
``summary``), each resumable, write into ``--root``; ``summary`` writes ``docs/results/rl-summary.json``
and, with ``--write-docs``, the tables of ``docs/rl.md``. The command parses its arguments and calls
:func:`vo_gym.agents.rl.experiment.run_step` (the ``rl`` extra), where the steps are described.
"""

from __future__ import annotations

import argparse

from vo_gym.agents.rl.experiment import run_step
from vo_gym.app.commands import (
    add_command,
    add_overwrite_argument,
    add_progress_argument,
    progress_from_args,
    same_named,
)

#: the steps, as :data:`vo_gym.agents.rl.experiment.STEPS` (not imported here: the command line starts
#: without loading the RL layer; a test checks that both agree)
STEPS = (
    "static", "train", "evaluate", "amortised-train", "amortised-evaluate", "summary",
    "scene-train", "scene-static", "scene-evaluate", "scene-summary",
)  # fmt: skip

HELP = "train and evaluate the learned lambda designs over several seeds against the best static lambda"
DESCRIPTION = """One step of the RL experiment (docs/rl.md): static (the two static lambda), train and
evaluate (the designs on a scenario kind), amortised-train and amortised-evaluate (SAC on LambdaTuning-v0),
summary (rl-summary.json, and the tables of docs/rl.md with --write-docs); scene-train, scene-static,
scene-evaluate and scene-summary (lambda per scene on SceneLambda-v0, SAC and TD3, for --kinds). Every step
resumes what an interrupted session left."""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "rl-experiment", run, help=HELP, description=DESCRIPTION)
    p.add_argument("step", choices=STEPS)
    p.add_argument(
        "--root", default="runs/experiment", help="directory of the runs (default runs/experiment)"
    )
    p.add_argument(
        "--scenario", default="random", choices=("random", "moving"), help="scenario kind (default random)"
    )
    p.add_argument("--designs", default=None, help="comma-separated designs (default: every design)")
    p.add_argument(
        "--kinds",
        default=None,
        help="scene-* steps: comma-separated scene kinds, random, moving, barn (default all three)",
    )
    p.add_argument(
        "--algos", default=None, help="scene-* steps: comma-separated algorithms, sac, td3 (default both)"
    )
    p.add_argument(
        "--seeds", default="0,1000,2000", help="training seeds, comma-separated (default 0,1000,2000)"
    )
    p.add_argument("--timesteps", type=int, default=500_000, help="env steps per run (default 500000)")
    p.add_argument("--valid", type=int, default=100, help="validation seeds (default 100)")
    p.add_argument("--test", type=int, default=200, help="held-out seeds (default 200)")
    p.add_argument(
        "--static-seeds", type=int, default=100, help="training scenarios of the static lambda (default 100)"
    )
    p.add_argument(
        "--vec-env", default="native", choices=("native", "dummy", "subproc"), help="default native"
    )
    p.add_argument("--workers", type=int, default=2, help="runs at a time (default 2)")
    add_progress_argument(p)
    p.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
        help="override a key of every design's configuration; repeatable",
    )  # fmt: skip
    g = p.add_argument_group("summary")
    g.add_argument(
        "--out",
        default="docs/results/rl-summary.json",
        help="the summary (default docs/results/rl-summary.json)",
    )
    g.add_argument(
        "--episodes-dir", default="docs/results/rl", help="per-seed episode CSVs (default docs/results/rl)"
    )
    add_overwrite_argument(g, "the summary and the episode files")
    g.add_argument("--extra-root", default=None, help="append the runs of another budget (its --root)")
    g.add_argument("--extra-timesteps", type=int, default=None, help="the budget of --extra-root")
    g.add_argument(
        "--write-docs", nargs="?", const="docs/rl.md", default=None, metavar="RL_MD",
        help="write the tables into RL_MD (default docs/rl.md)",
    )  # fmt: skip


def _seeds(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ValueError(f"--seeds must be comma-separated whole numbers, got {text!r}") from None


def _names(text: str | None) -> list[str] | None:
    return None if text is None else [x.strip() for x in text.split(",") if x.strip()]


#: the options that :func:`run_step` takes under their own names
_SAME_NAMED = (
    "root", "timesteps", "static_seeds", "vec_env", "overrides", "scenario", "workers", "out", "extra_root",
    "extra_timesteps", "overwrite",
)  # fmt: skip


def run(args: argparse.Namespace) -> int:
    text = run_step(
        args.step,
        train_seeds=_seeds(args.seeds),
        n_valid=args.valid,
        n_test=args.test,
        designs=None if args.designs is None else [d for d in args.designs.split(",") if d],
        episodes_dir=args.episodes_dir or None,
        docs=args.write_docs,
        progress=progress_from_args(args),
        kinds=_names(args.kinds),
        algos=_names(args.algos),
        **same_named(args, *_SAME_NAMED),
    )
    if text:
        print(text)
    return 0
