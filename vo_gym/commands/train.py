"""``vo-gym train``: train an SB3 agent from ``scripts/hyperparams/<EnvName>.yml`` (the ``rl`` extra)."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train",
        help="train a stable-baselines3 agent (amortised or adaptive lam)",
        description=(
            "Train an agent with the configuration of scripts/hyperparams/<EnvName>.yml (or --config), "
            "with command-line overrides. Resumes from the newest checkpoint in --out."
        ),
    )
    p.add_argument("--env", default="vo_gym/LambdaTuning-v0", help="env id (selects the YAML file)")
    p.add_argument("--config", help="a YAML file instead of the env's default one")
    p.add_argument("--algo", help="override the algorithm (ppo, sac, td3, a2c, ddpg)")
    p.add_argument("--timesteps", type=int, help="override total_timesteps")
    p.add_argument("--n-envs", type=int, help="override n_envs")
    p.add_argument("--seed", type=int, help="override seed")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override any key, dotted for nested ones (hyperparams.learning_rate=1e-3)")
    p.add_argument("--out", help="run directory (default runs/<EnvName>/<algo>-seed<seed>)")
    p.add_argument("--no-resume", action="store_true", help="start afresh even if --out has checkpoints")
    p.add_argument("--progress", action="store_true", help="show a progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import warnings

    from agents.rl import apply_overrides, load_config, train

    cfg = load_config(args.config or args.env)
    overrides = list(args.set)
    for key, value in (("algo", args.algo), ("total_timesteps", args.timesteps), ("n_envs", args.n_envs),
                       ("seed", args.seed)):
        if value is not None:
            overrides.append(f"{key}={value}")
    cfg = apply_overrides(cfg, overrides)
    out = Path(args.out) if args.out else Path("runs") / cfg["env_id"].split("/")[-1] / f"{cfg['algo']}-seed{cfg['seed']}"
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Training and eval env are not of the same type")
        res = train(cfg, out, resume=not args.no_resume, command=shlex.join(["vo-gym", *sys.argv[1:]]),
                    progress_bar=args.progress)
    src = f" (resumed from {res.resumed_from})" if res.resumed_from else ""
    print(f"trained {cfg['algo']} on {cfg['env_id']}: {res.num_timesteps} steps{src}; model {res.out / 'model.zip'}")
    return 0
