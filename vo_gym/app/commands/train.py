"""``vo-gym train``: train an SB3 agent from a run configuration (the ``rl`` extra).

The configurations shipped with vo-gym are package data (``vo_gym/agents/rl/hyperparams/<name>.yml``);
``--env`` selects ``<EnvName>.yml``, ``--config`` a name or any YAML file. The command parses its
arguments and calls :func:`vo_gym.agents.rl.training.train_from_options`. The run directory gets the
resolved ``config.yml``, the command line (``command.txt``), the software versions
(``versions.json``), checkpoints, evaluations, TensorBoard logs, ``policy.safetensors`` and
``model.zip``; see :mod:`vo_gym.agents.rl.training`. Running the same command again with
``--trust-pickle`` resumes from the newest checkpoint (an SB3 pickle: for your own runs only). An
``--out`` that holds files of these names but is not a run of vo-gym train (no ``config.yml`` and
``versions.json`` of train's) is refused unless ``--overwrite``. A progress bar (steps, steps per second,
the latest evaluation) shows on a terminal (``--progress`` / ``--no-progress``).
"""

from __future__ import annotations

import argparse

from vo_gym.agents.rl.training import command_line, train_from_options
from vo_gym.app.commands import (
    add_command,
    add_overwrite_argument,
    add_progress_argument,
    add_trust_pickle_argument,
    progress_from_args,
    same_named,
)

#: the line of ``vo-gym -h`` and the head of ``vo-gym train -h``
HELP = "train a stable-baselines3 agent (amortised or adaptive lambda)"
DESCRIPTION = """Train an agent with the shipped configuration <EnvName>.yml (or --config), with command-line
overrides. With --trust-pickle, resumes from the newest checkpoint in --out."""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "train", run, help=HELP, description=DESCRIPTION)
    p.add_argument(
        "--env",
        default="vo_gym/LambdaTuning-v0",
        help="env id, which selects the shipped configuration <EnvName>.yml (default vo_gym/LambdaTuning-v0)",
    )
    p.add_argument(
        "--config",
        help="a YAML file, or the name of a shipped configuration (e.g. VirtualObstacle-v0-moving), "
        "instead of the env's",
    )
    p.add_argument("--algo", help="override the algorithm (ppo, sac, td3, a2c, ddpg)")
    p.add_argument("--timesteps", type=int, help="override total_timesteps (env steps in all)")
    p.add_argument("--n-envs", type=int, help="override n_envs")
    p.add_argument("--seed", type=int, help="override seed (training env k is seeded seed + k)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override any key, dotted for nested ones (hyperparams.learning_rate=1e-3); repeatable",
    )
    p.add_argument(
        "--out",
        help="run directory (default runs/<config or EnvName>/<algo>-seed<seed>: one per configuration)",
    )
    p.add_argument("--no-resume", action="store_true", help="start afresh even if --out has checkpoints")
    add_trust_pickle_argument(
        p, "resume from the checkpoint in --out (with its replay buffer and reward statistics)"
    )
    add_progress_argument(p)
    add_overwrite_argument(p, "train's files in an --out that is not a run of vo-gym train")
    p.add_argument("--verbose", type=int, default=0, choices=(0, 1, 2), help="SB3 verbosity (default 0)")


#: the options that :func:`train_from_options` takes under their own names
_SAME_NAMED = (
    "env",
    "config",
    "algo",
    "timesteps",
    "n_envs",
    "seed",
    "out",
    "trust_pickle",
    "overwrite",
    "verbose",
)


def run(args: argparse.Namespace) -> int:
    res = train_from_options(
        overrides=args.set,
        resume=not args.no_resume,
        command=command_line("train", args),
        progress_bar=progress_from_args(args),
        **same_named(args, *_SAME_NAMED),
    )
    print(res.describe())
    return 0
