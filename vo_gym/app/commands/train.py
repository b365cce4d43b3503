"""``vo-gym train``: train an SB3 agent from ``scripts/hyperparams/<EnvName>.yml`` (the ``rl`` extra).

The run directory gets the resolved ``config.yml``, the command line (``command.txt``), the
software versions (``versions.json``), checkpoints, evaluations, TensorBoard logs and ``model.zip``;
see :mod:`vo_gym.agents.rl`. Running the same command again resumes from the newest checkpoint.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train",
        help="train a stable-baselines3 agent (amortised or adaptive lambda)",
        description=(
            "Train an agent with the configuration of scripts/hyperparams/<EnvName>.yml (or --config), "
            "with command-line overrides. Resumes from the newest checkpoint in --out."
        ),
    )
    p.add_argument(
        "--env",
        default="vo_gym/LambdaTuning-v0",
        help="env id, which selects scripts/hyperparams/<EnvName>.yml (default vo_gym/LambdaTuning-v0)",
    )
    p.add_argument(
        "--config", help="a YAML file, or the name of one in scripts/hyperparams/, instead of the env's"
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
    p.add_argument("--out", help="run directory (default runs/<EnvName>/<algo>-seed<seed>)")
    p.add_argument("--no-resume", action="store_true", help="start afresh even if --out has checkpoints")
    p.add_argument("--progress", action="store_true", help="show a progress bar")
    p.add_argument("--verbose", type=int, default=0, choices=(0, 1, 2), help="SB3 verbosity (default 0)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from vo_gym.agents.rl import apply_overrides, command_line, load_config, train

    cfg = load_config(args.config or args.env)
    if args.config and args.env != "vo_gym/LambdaTuning-v0" and cfg["env_id"] != args.env:
        raise ValueError(
            f"--env {args.env!r} disagrees with env_id {cfg['env_id']!r} of --config {args.config!r}"
        )
    overrides = list(args.set)
    for key, value in (
        ("algo", args.algo),
        ("total_timesteps", args.timesteps),
        ("n_envs", args.n_envs),
        ("seed", args.seed),
    ):
        if value is not None:
            overrides.append(f"{key}={value}")
    cfg = apply_overrides(cfg, overrides)
    out = (
        Path(args.out)
        if args.out
        else Path("runs") / cfg["env_id"].split("/")[-1] / f"{cfg['algo']}-seed{cfg['seed']}"
    )
    res = train(
        cfg,
        out,
        resume=not args.no_resume,
        command=command_line("train", args),
        progress_bar=args.progress,
        verbose=args.verbose,
    )
    src = f" (resumed from {res.resumed_from})" if res.resumed_from else ""
    rate = (
        f", {res.session_steps / res.wall_time:.0f} steps/s"
        if res.wall_time > 0 and res.session_steps
        else ""
    )
    print(
        f"trained {cfg['algo']} on {cfg['env_id']}: {res.num_timesteps} steps{src}{rate}; model {res.model_path}"
    )
    return 0
