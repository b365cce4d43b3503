"""``vo-gym evaluate``: a trained policy against static λ on held-out seeds (the ``rl`` extra).

The command parses its arguments and calls :func:`vo_gym.agents.rl.evaluate.evaluate_run`, which
holds the modes (adaptive on ``VirtualObstacle-v0``, amortised on ``LambdaTuning-v0``), the seed rules
and the reports. The policy is loaded from ``policy.safetensors`` and the run's ``config.yml``, without
unpickling anything; ``--trust-pickle`` allows a run that has only SB3 zips (your own runs only).
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any, TypeVar

from vo_gym.agents.rl.evaluate import AdaptiveOptions, AmortisedOptions, evaluate_run, parse_seed_list
from vo_gym.agents.rl.seeds import AMORTISED_HELD_OUT_SEED
from vo_gym.agents.rl.training import command_line
from vo_gym.app.commands import (
    add_command,
    add_overwrite_argument,
    add_progress_argument,
    add_trust_pickle_argument,
    progress_from_args,
)
from vo_gym.core.paper import PAPER_LAMBDA

#: the line of ``vo-gym -h`` and the head of ``vo-gym evaluate -h``
HELP = "evaluate a trained policy against static lambda on held-out seeds"
DESCRIPTION = """Evaluate a vo-gym train run on held-out seeds. On VirtualObstacle-v0 (adaptive lambda): the
policy, the best static lambda (tuning harness and env grid), a default lambda and plain APF; on
LambdaTuning-v0 (amortised lambda): regret against the per-configuration optimum."""


#: the options of the amortised mode, the fields of :class:`AmortisedOptions` (their defaults its own, shown
#: in the help): type, help and what the help adds after the default
_AMORTISED = {
    "configs": (int, "held-out configurations", ""),
    "config_seed": (int, "their seed", ""),
    "resolution": (float, "dense grid of the optimum", ""),
    "static_configs": (int, "training configurations for the single static lambda", "; 0: none"),
}


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "evaluate", run, help=HELP, description=DESCRIPTION)
    p.add_argument(
        "--run", required=True, help="run directory of vo-gym train (or a policy .safetensors inside one)"
    )
    p.add_argument(
        "--which",
        default="final",
        choices=("final", "best", "latest"),
        help="policy.safetensors, eval/best_policy.safetensors or the newest checkpoint (default final)",
    )
    p.add_argument(
        "--mode",
        default="auto",
        choices=("auto", "adaptive", "amortised"),
        help="default: from the run's env id",
    )
    p.add_argument("--out", default="runs/evaluation", help="output directory (default runs/evaluation)")
    p.add_argument("--stem", help="file name stem (default evaluation-<scenario> or amortised)")
    p.add_argument("--name", help="the policy's row label")
    g = p.add_argument_group("adaptive mode")
    g.add_argument("--episodes", type=int, default=200, help="held-out seeds (default 200)")
    g.add_argument("--seed0", type=int, default=None, help="first held-out seed (default 1000000)")
    g.add_argument("--scenario", help="override the run's scenario (e.g. moving)")
    g.add_argument("--static-lam", type=float, help="use this static lambda instead of tuning it")
    g.add_argument(
        "--static-seeds",
        type=int,
        default=100,
        help="training scenarios (seeds 0..N-1) on which the static lambda is tuned (default 100)",
    )
    g.add_argument(
        "--static-method", default="grid", help="harness tuner for the static lambda (default grid)"
    )
    g.add_argument(
        "--collisions",
        default="fail",
        choices=("fail", "allow"),
        help="the harness' static lambda: a path through an obstacle fails (default) or counts "
        "(the paper's F)",
    )
    g.add_argument(
        "--no-env-grid", action="store_true", help="skip the static lambda tuned by a grid in the env"
    )
    g.add_argument(
        "--default-lam", type=float, default=None, help=f"the fixed default lambda (default {PAPER_LAMBDA:g})"
    )
    g.add_argument("--no-apf", action="store_true", help="leave out plain APF")
    g.add_argument("--plot-seeds", help="comma-separated held-out seeds to draw (default the first 4)")
    g.add_argument("--no-plot", action="store_true", help="no figure")
    a = p.add_argument_group("amortised mode")
    defaults = AmortisedOptions()
    for name, (kind, text, note) in _AMORTISED.items():
        value = getattr(defaults, name)
        shown = AMORTISED_HELD_OUT_SEED if value is None else value  # (config_seed's None: the held-out seed)
        a.add_argument(
            f"--{name.replace('_', '-')}", type=kind, default=value, help=f"{text} (default {shown}{note})"
        )
    add_progress_argument(p)
    add_overwrite_argument(p, "the report's files in --out")
    add_trust_pickle_argument(p, "allow a run that has only SB3 zips")


T = TypeVar("T")

_ADAPTIVE_ONLY = {
    "episodes",
    "seed0",
    "scenario",
    "static_lam",
    "static_seeds",
    "static_method",
    "collisions",
    "no_env_grid",
    "default_lam",
    "no_apf",
    "plot_seeds",
    "no_plot",
}
_AMORTISED_ONLY = set(_AMORTISED)


def _options(cls: type[T], args: argparse.Namespace, **given: Any) -> T:
    """The options dataclass ``cls`` from the parsed arguments named as its fields, and ``given``."""
    named = {f.name: getattr(args, f.name) for f in dataclasses.fields(cls) if f.name not in given}
    return cls(**named, **given)


def run(args: argparse.Namespace) -> int:
    def command(mode: str) -> str:
        other = _AMORTISED_ONLY if mode == "adaptive" else _ADAPTIVE_ONLY
        return command_line(
            "evaluate", argparse.Namespace(**{k: v for k, v in vars(args).items() if k not in other})
        )

    report = evaluate_run(
        args.run,
        which=args.which,
        mode=args.mode,
        out=args.out,
        stem=args.stem,
        name=args.name,
        adaptive=_options(
            AdaptiveOptions,
            args,
            env_grid=not args.no_env_grid,
            apf=not args.no_apf,
            plot_seeds=None if args.plot_seeds is None else parse_seed_list(args.plot_seeds, "--plot-seeds"),
            plot=not args.no_plot,
        ),
        amortised=_options(AmortisedOptions, args),
        command=command,
        progress=progress_from_args(args),
        trust_pickle=args.trust_pickle,
        overwrite=args.overwrite,
    )
    print(report.text)
    print("wrote " + ", ".join(str(p) for p in report.written))
    return 0
