"""``vo-gym evaluate``: a trained policy against static λ on held-out seeds (the ``rl`` extra).

Two modes, chosen from the run's env id (or ``--mode``):

- ``adaptive`` (a run on ``VirtualObstacle-v0``): the policy, the best static λ of the tuning harness,
  the best static λ of a grid in the env itself, a fixed default λ and the plain APF, on the same
  held-out seeds; a table with 95 % intervals (Markdown and CSV), the episodes (CSV), a figure of the
  paths on a few scenarios, and the paired difference of F between the policy and each static λ.
- ``amortised`` (a run on ``LambdaTuning-v0``): the regret in F and in λ of the amortised tuner against
  the per-configuration optimum on held-out configurations, with a uniformly random λ, a single
  static λ and the paper's λ as baselines.

Every file is written atomically; nothing is written until the evaluation is complete.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate",
        help="evaluate a trained policy against static lambda on held-out seeds",
        description=(
            "Evaluate a vo-gym train run on held-out seeds. On VirtualObstacle-v0 (adaptive lambda): the "
            "policy, the best static lambda (tuning harness and env grid), a default lambda and plain APF; "
            "on LambdaTuning-v0 (amortised lambda): regret against the per-configuration optimum."
        ),
    )
    p.add_argument("--run", required=True, help="run directory of vo-gym train (or a model .zip inside one)")
    p.add_argument(
        "--which",
        default="final",
        choices=("final", "best", "latest"),
        help="model.zip, eval/best_model.zip or the newest checkpoint (default final)",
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
        "--no-env-grid", action="store_true", help="skip the static lambda tuned by a grid in the env"
    )
    g.add_argument("--default-lam", type=float, default=None, help="the fixed default lambda (default 0.48)")
    g.add_argument("--no-apf", action="store_true", help="leave out plain APF")
    g.add_argument("--plot-seeds", help="comma-separated held-out seeds to draw (default the first 4)")
    g.add_argument("--no-plot", action="store_true", help="no figure")
    a = p.add_argument_group("amortised mode")
    a.add_argument("--configs", type=int, default=200, help="held-out configurations (default 200)")
    a.add_argument("--config-seed", type=int, default=None, help="their seed (default 2000000)")
    a.add_argument(
        "--resolution", type=float, default=0.001, help="dense grid of the optimum (default 0.001)"
    )
    a.add_argument(
        "--static-configs",
        type=int,
        default=200,
        help="training configurations for the single static lambda (default 200; 0: none)",
    )
    p.add_argument("--progress", action="store_true", help="show a progress bar")
    p.set_defaults(func=run)


_ADAPTIVE_ONLY = {
    "episodes",
    "seed0",
    "scenario",
    "static_lam",
    "static_seeds",
    "static_method",
    "no_env_grid",
    "default_lam",
    "no_apf",
    "plot_seeds",
    "no_plot",
}
_AMORTISED_ONLY = {"configs", "config_seed", "resolution", "static_configs"}


def _positive(name: str, v: int | None, low: int = 1) -> None:
    if v is not None and v < low:
        raise ValueError(f"{name} must be >= {low}, got {v}")


def run(args: argparse.Namespace) -> int:
    from vo_gym.agents.rl import command_line, load_run

    _positive("--episodes", args.episodes)
    _positive("--configs", args.configs)
    _positive("--static-seeds", args.static_seeds)
    _positive("--static-configs", args.static_configs, 0)
    _positive("--seed0", args.seed0, 0)
    _positive("--config-seed", args.config_seed, 0)
    run_path = Path(args.run)
    if not run_path.exists():
        raise ValueError(f"--run {args.run!r} does not exist; expected a run directory of vo-gym train")
    model, cfg = load_run(run_path, args.which)
    env_id = cfg["env_id"].split(":")[-1]
    mode = args.mode
    if mode == "auto":
        mode = {"vo_gym/VirtualObstacle-v0": "adaptive", "vo_gym/LambdaTuning-v0": "amortised"}.get(env_id)
        if mode is None:
            raise ValueError(
                f"--run {args.run!r} was trained on {env_id!r}: pass --mode adaptive or amortised"
            )
    other = _AMORTISED_ONLY if mode == "adaptive" else _ADAPTIVE_ONLY
    command = command_line(
        "evaluate", argparse.Namespace(**{k: v for k, v in vars(args).items() if k not in other})
    )
    if mode == "amortised":
        return _amortised(args, model, cfg, command)
    return _adaptive(args, model, cfg, command)


def _adaptive(args: argparse.Namespace, model: Any, cfg: dict[str, Any], command: str) -> int:
    from vo_gym.agents.base import write_text_atomic
    from vo_gym.agents.evaluation import (
        DEFAULT_LAMBDA,
        HELD_OUT_SEED0,
        ClassicAPF,
        FixedLambda,
        PolicyController,
        best_static_lambda,
        env_grid_lambda,
        evaluate_controllers,
        format_table,
        held_out_seeds,
        paired_difference,
        plot_paths,
        summarise,
        write_episodes,
        write_table,
    )

    if cfg["env_id"].split(":")[-1] != "vo_gym/VirtualObstacle-v0":
        raise ValueError(f"--mode adaptive needs a run on vo_gym/VirtualObstacle-v0, got {cfg['env_id']!r}")
    env_kwargs = dict(cfg["env_kwargs"])
    if args.scenario:
        env_kwargs["scenario"] = args.scenario
    scenario = str(env_kwargs.get("scenario", "paper-a3"))
    seed0 = HELD_OUT_SEED0 if args.seed0 is None else args.seed0
    seeds = held_out_seeds(args.episodes, seed0)
    train_lo, train_hi = int(cfg["seed"]), int(cfg["seed"]) + int(cfg["n_envs"])
    clash = [
        s for s in seeds if train_lo <= s < train_hi or s == int(cfg["eval_seed"]) or s < args.static_seeds
    ]
    if clash:
        raise ValueError(
            f"--seed0 {seed0}: held-out seeds {clash[:5]} are used in training (env seeds {train_lo}..{train_hi - 1}, "
            f"eval_seed {cfg['eval_seed']}, static-lambda seeds 0..{args.static_seeds - 1}); use seeds >= {HELD_OUT_SEED0}"
        )
    plot: list[int] = []
    if not args.no_plot:
        if args.plot_seeds:
            try:
                plot = [int(x) for x in args.plot_seeds.split(",") if x.strip()]
            except ValueError:
                raise ValueError(
                    f"--plot-seeds must be comma-separated seeds, got {args.plot_seeds!r}"
                ) from None
            missing = [s for s in plot if s not in seeds]
            if missing or not plot:
                raise ValueError(
                    f"--plot-seeds {args.plot_seeds!r}: expected some of the held-out seeds "
                    f"{seeds[0]}..{seeds[-1]}, got {missing or plot}"
                )
        else:
            plot = seeds[:4]
    name = args.name or f"adaptive ({cfg['algo'].upper()})"
    policy = PolicyController(name=name, env_kwargs={}, wrappers=tuple(cfg["wrappers"]), model=model)
    static_info: dict[str, Any] = {}
    controllers = [policy]
    if args.static_lam is not None:
        controllers.append(FixedLambda(name=f"static λ = {args.static_lam:g} (given)", lam=args.static_lam))
        static_info["given"] = args.static_lam
    else:
        lam_h, res = best_static_lambda(env_kwargs, range(args.static_seeds), method=args.static_method)
        static_info["harness"] = {
            "lam": lam_h,
            "method": args.static_method,
            "seeds": f"0..{args.static_seeds - 1}",
            "score": res.best.score,
            "success": res.best.success,
        }
        controllers.append(FixedLambda(name=f"best static λ = {lam_h:.2f} (harness)", lam=lam_h))
        if not args.no_env_grid:
            penalty = _unreached_penalty(cfg["wrappers"])
            lam_e, rows = env_grid_lambda(
                env_kwargs,
                range(args.static_seeds),
                unreached_penalty=penalty["unreached"],
                collision_penalty=penalty["collision"],
            )
            static_info["env_grid"] = {
                "lam": lam_e,
                "seeds": f"0..{args.static_seeds - 1}",
                "grid": rows,
                **penalty,
            }
            if abs(lam_e - lam_h) > 1e-12:
                controllers.append(FixedLambda(name=f"best static λ = {lam_e:.2f} (env grid)", lam=lam_e))
    default_lam = DEFAULT_LAMBDA if args.default_lam is None else args.default_lam
    controllers.append(FixedLambda(name=f"default λ = {default_lam:g}", lam=default_lam))
    if not args.no_apf:
        controllers.append(ClassicAPF(name="plain APF (no VO)"))
    episodes = evaluate_controllers(controllers, env_kwargs, seeds, progress=args.progress)
    rows = summarise(episodes)
    diffs = [paired_difference(episodes, policy.name, c.name) for c in controllers[1:]]
    stem = args.stem or f"evaluation-{scenario}"
    out = Path(args.out)
    pre = (
        f"`{command}`: {len(seeds)} held-out seeds {seeds[0]}..{seeds[-1]} of scenario `{scenario}`; "
        f"run `{args.run}` ({cfg['algo']}, {model.num_timesteps} steps). Cells: value [95 % interval]."
    )
    diff_lines = [
        "",
        "Paired difference of F, policy minus controller, on the seeds both reached (negative: the policy is better):",
        "",
    ]
    for d in diffs:
        if d["mean"] is None:
            diff_lines.append(f"- vs {d['b']}: no common reached seed")
        else:
            diff_lines.append(
                f"- vs {d['b']}: {d['mean']:+.3f} [{d['lo']:+.3f}, {d['hi']:+.3f}] over {d['seeds']} seeds "
                f"(policy lower on {d['a_better']}, higher on {d['b_better']})"
            )
    md, csv_path = write_table(rows, out, stem=stem, preamble=pre)
    write_text_atomic(md, md.read_text() + "\n".join(diff_lines) + "\n")
    ep_path = write_episodes(episodes, out / f"{stem}_episodes.csv")
    meta = {
        "command": command,
        "run": str(args.run),
        "which": args.which,
        "env_kwargs": env_kwargs,
        "seeds": [seeds[0], seeds[-1]],
        "static": static_info,
        "default_lam": default_lam,
        "paired_differences": diffs,
    }
    write_text_atomic(out / f"{stem}.json", json.dumps(meta, indent=1, default=str) + "\n")
    print(format_table(rows))
    print("\n".join(diff_lines))
    written = [md, csv_path, ep_path, out / f"{stem}.json"]
    if plot:
        written.append(plot_paths(episodes, plot, out / f"{stem}_paths.png"))
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def _unreached_penalty(wrappers: list[Any]) -> dict[str, float]:
    """The FitnessReward / CollisionPenalty settings of the run's wrappers (what it was trained on)."""
    out = {"unreached": 100.0, "collision": 0.0}
    for w in wrappers:
        name, kw = (w, {}) if isinstance(w, str) else next(iter(w.items()))
        kw = kw or {}
        if name == "fitness_reward":
            out["unreached"] = float(kw.get("unreached_penalty", 100.0))
        elif name == "collision_penalty":
            out["collision"] = float(kw.get("penalty", 100.0))
    return out


def _amortised(args: argparse.Namespace, model: Any, cfg: dict[str, Any], command: str) -> int:
    from vo_gym.agents.amortised import (
        AMORTISED_HELD_OUT_SEED,
        AmortisedTuner,
        evaluate_amortised,
        format_regret_table,
        summarise_regret,
    )
    from vo_gym.agents.base import write_text_atomic
    from vo_gym.agents.evaluation import _csv_text

    tuner = AmortisedTuner(model, cfg)
    seed = AMORTISED_HELD_OUT_SEED if args.config_seed is None else args.config_seed
    results, info = evaluate_amortised(
        tuner, args.configs, seed=seed, resolution=args.resolution, static_configs=args.static_configs
    )
    rows = summarise_regret(results)
    stem = args.stem or "amortised"
    out = Path(args.out)
    scenario = cfg["env_kwargs"].get("scenario", "paper-a3")
    pre = (
        f"`{command}`: {args.configs} held-out robot configurations (seed {seed}) on `{scenario}`; run "
        f"`{args.run}` ({cfg['algo']}, {model.num_timesteps} steps); optimum: Algorithm 2 at resolution "
        f"{args.resolution}; single static λ = {info['static_lambda']} tuned on {args.static_configs} training "
        f"configurations (seed {info['static_seed']}). Regret in F = F(λ) − F(λ*), in λ = |λ − λ*|; "
        "the random λ row is the exact expectation over a uniform λ."
    )
    table = format_regret_table(rows)
    md = write_text_atomic(out / f"{stem}.md", pre + "\n\n" + table + "\n")
    csv_path = write_text_atomic(out / f"{stem}.csv", _csv_text(rows))
    per = write_text_atomic(out / f"{stem}_configs.csv", _csv_text([r.row() for r in results]))
    write_text_atomic(out / f"{stem}.json", json.dumps({"command": command, **info}, indent=1) + "\n")
    tuner.close()
    print(table)
    print(f"wrote {md}, {csv_path}, {per}, {out / f'{stem}.json'}")
    return 0
