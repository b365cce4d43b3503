"""``vo-gym evaluate`` as a function: a trained run against static λ on held-out seeds.

:func:`evaluate_run` loads a run's policy (without unpickling, see :mod:`vo_gym.agents.rl.policy_files`),
picks the mode from the run's env id and writes the reports; the command only parses its arguments.

- ``adaptive`` (a run on ``VirtualObstacle-v0``, :func:`evaluate_adaptive`): the policy, the best
  static λ of the tuning harness, the best static λ of a grid in the env itself, a fixed default λ
  and the plain APF, on the same held-out seeds; a table with 95 % intervals (Markdown and CSV), the
  episodes (CSV), a figure of the paths on a few scenarios, and the paired difference of F between
  the policy and each static λ.
- ``amortised`` (a run on ``LambdaTuning-v0``, :func:`evaluate_amortised_run`): the regret in F and
  in λ of the amortised tuner against the per-configuration optimum on held-out configurations, with
  a uniformly random λ, a single static λ and the paper's λ as baselines.

The seed rules: held-out seeds start at :data:`~vo_gym.agents.rl.seeds.HELD_OUT_SEED0` and may not
meet a seed of training (the env seeds ``seed .. seed + n_envs - 1``, ``eval_seed``) nor of the
static-λ tuning (``0 .. static_seeds - 1``). Every file is written atomically; nothing is written
until the evaluation is complete.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vo_gym.agents.rl.amortised import (
    AmortisedTuner,
    evaluate_amortised,
    format_regret_table,
    summarise_regret,
)
from vo_gym.agents.rl.config import wrapper_spec
from vo_gym.agents.rl.episodes import (
    csv_text,
    evaluate_policies,
    format_table,
    held_out_seeds,
    paired_difference,
    plot_paths,
    summarise,
    write_episodes,
    write_table,
)
from vo_gym.agents.rl.policies import ClassicAPFPolicy, LearnedPolicy, StaticLambdaPolicy
from vo_gym.agents.rl.policy_files import load_run
from vo_gym.agents.rl.seeds import AMORTISED_HELD_OUT_SEED, HELD_OUT_SEED0, STATIC_SEEDS
from vo_gym.agents.rl.static_lambda import best_static_lambda, env_grid_lambda
from vo_gym.core import generators
from vo_gym.core.algorithm2 import lambda_grid
from vo_gym.core.config import check_real, shown
from vo_gym.core.io import check_new_files, check_out, write_text_atomic
from vo_gym.core.paper import PAPER_LAMBDA, TEST_SCENARIO

__all__ = [
    "MAX_EPISODES",
    "MODES",
    "AdaptiveOptions",
    "AmortisedOptions",
    "EvaluationReport",
    "ReportTarget",
    "run_mode",
    "evaluate_run",
    "evaluate_adaptive",
    "evaluate_amortised_run",
    "parse_seed_list",
    "training_penalties",
]

#: The mode of each env id.
MODES = {"vo_gym/VirtualObstacle-v0": "adaptive", "vo_gym/LambdaTuning-v0": "amortised"}


#: The most held-out episodes (``--episodes``) or robot configurations (``--configs``,
#: ``--static-configs``) of one evaluation: the time of as many episodes or tunings, and their rows.
MAX_EPISODES: int = 100_000


def _at_least(name: str, v: int | None, low: int = 1, cap: int | None = None, attr: str = "") -> None:
    if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < low):
        raise ValueError(f"{name} must be a whole number >= {low}, got {shown(v)}")
    if v is not None and cap is not None and v > cap:
        raise ValueError(f"{name} must be <= {cap} ({attr}), got {shown(v)}; to go beyond, raise {attr}")


_EPISODES = "vo_gym.agents.rl.evaluate.MAX_EPISODES"


@dataclass(frozen=True)
class ReportTarget:
    """What an evaluation's report records and where it goes (both modes).

    Attributes:
        run: the run evaluated, as recorded (its directory or policy file).
        out: the folder of the report's files.
        stem: the files' common name (``None``: ``evaluation-<scenario>`` or ``amortised``).
        command: the command line recorded in the report.
        overwrite: replace the report's files if they exist (else refused before anything is evaluated).
        progress: show a progress bar while the episodes or tunings run.
    """

    run: str
    out: str | Path = "runs/evaluation"
    stem: str | None = None
    command: str = ""
    overwrite: bool = False
    progress: bool = False


@dataclass
class AdaptiveOptions:
    """The settings of the adaptive mode (the option names of ``vo-gym evaluate`` in brackets).

    Attributes:
        episodes: held-out seeds (``--episodes``), from ``seed0`` (``--seed0``, default
            :data:`~vo_gym.agents.rl.seeds.HELD_OUT_SEED0`).
        scenario: replaces the run's scenario (``--scenario``, e.g. ``moving``).
        static_lam: a given static λ instead of tuning one (``--static-lam``).
        static_seeds: training scenarios ``0 .. static_seeds - 1`` on which the static λ are tuned.
        static_method: the harness tuner of the static λ (``grid``, ``ga``, ``tpe``, ``gp``, ``cma``).
        collisions: the harness' rule for a path through an obstacle: ``fail`` (default) or ``allow``
            (the paper's collision-blind objective).
        env_grid: also tune a static λ by a grid in the env itself (``--no-env-grid``: no).
        default_lam: the fixed default λ (default :data:`~vo_gym.core.paper.PAPER_LAMBDA`, 0.48).
        apf: include the plain APF (``--no-apf``: no).
        plot_seeds: held-out seeds to draw (default the first 4); ``plot=False``: no figure.
    """

    episodes: int = 200
    seed0: int | None = None
    scenario: str | None = None
    static_lam: float | None = None
    static_seeds: int = STATIC_SEEDS
    static_method: str = "grid"
    collisions: str = "fail"
    env_grid: bool = True
    default_lam: float | None = None
    apf: bool = True
    plot_seeds: Sequence[int] | None = None
    plot: bool = True

    def check(self) -> None:
        _at_least("--episodes", self.episodes, cap=MAX_EPISODES, attr=_EPISODES)
        _at_least(
            "--static-seeds",
            self.static_seeds,
            cap=generators.MAX_SCENARIOS,
            attr="vo_gym.core.generators.MAX_SCENARIOS",
        )
        _at_least("--seed0", self.seed0, 0)
        if self.collisions not in ("fail", "allow"):
            raise ValueError(f"--collisions must be 'fail' or 'allow', got {self.collisions!r}")


@dataclass
class AmortisedOptions:
    """The settings of the amortised mode: ``configs`` held-out robot configurations drawn from
    ``config_seed`` (default :data:`~vo_gym.agents.rl.seeds.AMORTISED_HELD_OUT_SEED`), the optimum on a
    grid of ``resolution``, a single static λ tuned on ``static_configs`` training configurations."""

    configs: int = 200
    config_seed: int | None = None
    resolution: float = 0.001
    static_configs: int = 200

    def check(self) -> None:
        _at_least("--configs", self.configs, cap=MAX_EPISODES, attr=_EPISODES)
        _at_least("--static-configs", self.static_configs, 0, cap=MAX_EPISODES, attr=_EPISODES)
        _at_least("--config-seed", self.config_seed, 0)
        lambda_grid(check_real("--resolution", self.resolution, positive=True))  # its cap on the points


@dataclass
class EvaluationReport:
    """What :func:`evaluate_run` produced: the text to print and the files it wrote."""

    mode: str
    text: str
    written: list[Path] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)


def parse_seed_list(text: str, what: str = "--plot-seeds") -> list[int]:
    """Comma-separated seeds (``"1000000,1000004"``) as a list; ``ValueError`` naming ``what``."""
    try:
        return [int(x) for x in str(text).split(",") if x.strip()]
    except ValueError:
        raise ValueError(f"{what} must be comma-separated seeds, got {text!r}") from None


def run_mode(cfg: dict[str, Any], mode: str = "auto", run: Any = "") -> str:
    """``adaptive`` or ``amortised``: ``mode``, or (``auto``) the mode of the run's env id."""
    env_id = cfg["env_id"].split(":")[-1]
    if mode == "auto":
        got = MODES.get(env_id)
        if got is None:
            raise ValueError(
                f"--run {str(run)!r} was trained on {env_id!r}: pass --mode adaptive or amortised"
            )
        return got
    if mode not in ("adaptive", "amortised"):
        raise ValueError(f"--mode must be auto, adaptive or amortised, got {mode!r}")
    return mode


def evaluate_run(
    run: str | Path,
    *,
    which: str = "final",
    mode: str = "auto",
    out: str | Path = "runs/evaluation",
    stem: str | None = None,
    name: str | None = None,
    adaptive: AdaptiveOptions | None = None,
    amortised: AmortisedOptions | None = None,
    command: str | Callable[[str], str] | None = None,
    progress: bool = False,
    trust_pickle: bool = False,
    overwrite: bool = False,
) -> EvaluationReport:
    """Evaluate the run ``run`` (a ``vo-gym train`` directory, or a policy file inside one).

    ``command`` is the command line recorded in the reports, or a function of the mode that gives it
    (so that it lists only the options of that mode). ``trust_pickle`` allows loading a run that has
    only SB3 zips (they are unpickled: for the user's own runs). The report's files in ``out`` must not
    exist yet (refused before anything is evaluated), unless ``overwrite``.
    """
    check_out(out)
    adaptive = _checked(adaptive, AdaptiveOptions)
    amortised = _checked(amortised, AmortisedOptions)
    run_path = Path(run)
    if not run_path.exists():
        raise ValueError(f"--run {str(run)!r} does not exist; expected a run directory of vo-gym train")
    model, cfg = load_run(run_path, which, trust_pickle=trust_pickle)
    mode = run_mode(cfg, mode, run)
    cmd = command(mode) if callable(command) else (command or f"evaluate_run({str(run)!r})")
    report = ReportTarget(str(run), out, stem, cmd, overwrite=overwrite, progress=progress)
    if mode == "amortised":
        return evaluate_amortised_run(model, cfg, report, amortised)
    return evaluate_adaptive(model, cfg, report, adaptive, which=which, name=name)


def _checked(options: Any, default: type) -> Any:
    """``options`` (or ``default()`` for None) once its ``check`` has passed."""
    options = options or default()
    options.check()
    return options


def _clashing_seeds(seeds: Sequence[int], cfg: dict[str, Any], static_seeds: int) -> list[int]:
    lo, hi = int(cfg["seed"]), int(cfg["seed"]) + int(cfg["n_envs"])
    return [s for s in seeds if lo <= s < hi or s == int(cfg["eval_seed"]) or s < static_seeds]


def training_penalties(wrappers: Sequence[Any]) -> dict[str, float]:
    """The FitnessReward / CollisionPenalty settings of the run's wrappers (what it was trained on)."""
    out = {"unreached": 100.0, "collision": 0.0}
    for w in wrappers:
        name, kw = wrapper_spec(w)
        if name == "fitness_reward":
            out["unreached"] = float(kw.get("unreached_penalty", 100.0))
        elif name == "collision_penalty":
            out["collision"] = float(kw.get("penalty", 100.0))
    return out


def _difference_lines(diffs: Sequence[dict[str, Any]]) -> list[str]:
    lines = [
        "",
        "Paired difference of F, learned policy minus the other, on the seeds both reached (negative: the "
        "learned policy is better):",
        "",
    ]
    for d in diffs:
        if d["mean"] is None:
            lines.append(f"- vs {d['b']}: no common reached seed")
        else:
            lines.append(
                f"- vs {d['b']}: {d['mean']:+.3f} [{d['lo']:+.3f}, {d['hi']:+.3f}] over {d['seeds']} seeds "
                f"(learned lower on {d['a_better']}, higher on {d['b_better']})"
            )
    return lines


def evaluate_adaptive(
    model: Any,
    cfg: dict[str, Any],
    report: ReportTarget,
    options: AdaptiveOptions | None = None,
    *,
    which: str = "final",
    name: str | None = None,
) -> EvaluationReport:
    """The adaptive mode: ``model`` (trained with ``cfg`` on VirtualObstacle-v0) against static λ; ``which``
    is the policy file's name and ``name`` the learned policy's row in the table."""
    opt = _checked(options, AdaptiveOptions)
    run, command, progress = report.run, report.command, report.progress
    if cfg["env_id"].split(":")[-1] != "vo_gym/VirtualObstacle-v0":
        raise ValueError(f"--mode adaptive needs a run on vo_gym/VirtualObstacle-v0, got {cfg['env_id']!r}")
    env_kwargs = dict(cfg["env_kwargs"])
    if opt.scenario:
        env_kwargs["scenario"] = opt.scenario
    scenario = str(env_kwargs.get("scenario", TEST_SCENARIO))
    seed0 = HELD_OUT_SEED0 if opt.seed0 is None else opt.seed0
    seeds = held_out_seeds(opt.episodes, seed0)
    clash = _clashing_seeds(seeds, cfg, opt.static_seeds)
    if clash:
        lo, hi = int(cfg["seed"]), int(cfg["seed"]) + int(cfg["n_envs"]) - 1
        raise ValueError(
            f"--seed0 {seed0}: held-out seeds {clash[:5]} are used in training (env seeds {lo}..{hi}, "
            f"eval_seed {cfg['eval_seed']}, static-lambda seeds 0..{opt.static_seeds - 1}); use seeds >= "
            f"{HELD_OUT_SEED0}"
        )
    plot: list[int] = []
    if opt.plot:
        if opt.plot_seeds is not None:
            plot = [int(s) for s in opt.plot_seeds]
            missing = [s for s in plot if s not in seeds]
            if missing or not plot:
                raise ValueError(
                    f"--plot-seeds {list(opt.plot_seeds)}: expected some of the held-out seeds "
                    f"{seeds[0]}..{seeds[-1]}, got {missing or plot}"
                )
        else:
            plot = seeds[:4]
    stem = report.stem or f"evaluation-{scenario}"
    out = Path(report.out)
    names = [f"{stem}.md", f"{stem}.csv", f"{stem}_episodes.csv", f"{stem}.json"]
    check_new_files(
        [out / n for n in names + ([f"{stem}_paths.png"] if plot else [])], overwrite=report.overwrite
    )
    learned = LearnedPolicy(
        name=name or f"adaptive ({cfg['algo'].upper()})",
        env_kwargs={},
        wrappers=tuple(cfg["wrappers"]),
        model=model,
    )
    static_info: dict[str, Any] = {}
    policies: list[Any] = [learned]
    if opt.static_lam is not None:
        policies.append(StaticLambdaPolicy(name=f"static λ = {opt.static_lam:g} (given)", lam=opt.static_lam))
        static_info["given"] = opt.static_lam
    else:
        lam_h, res = best_static_lambda(
            env_kwargs,
            range(opt.static_seeds),
            method=opt.static_method,
            collisions=opt.collisions,
            progress=progress,
        )
        static_info["harness"] = {
            "lam": lam_h,
            "method": opt.static_method,
            "collisions": opt.collisions,
            "seeds": f"0..{opt.static_seeds - 1}",
            "score": res.best.score,
            "success": res.best.success,
        }
        collision = getattr(res.best, "collision", None)
        if collision is not None:
            static_info["harness"]["collision"] = collision
        policies.append(StaticLambdaPolicy(name=f"best static λ = {lam_h:.2f} (harness)", lam=lam_h))
        if opt.env_grid:
            penalty = training_penalties(cfg["wrappers"])
            lam_e, rows = env_grid_lambda(
                env_kwargs,
                range(opt.static_seeds),
                unreached_penalty=penalty["unreached"],
                collision_penalty=penalty["collision"],
                progress=progress,
            )
            static_info["env_grid"] = {
                "lam": lam_e,
                "seeds": f"0..{opt.static_seeds - 1}",
                "grid": rows,
                **penalty,
            }
            if abs(lam_e - lam_h) > 1e-12:
                policies.append(StaticLambdaPolicy(name=f"best static λ = {lam_e:.2f} (env grid)", lam=lam_e))
    default_lam = PAPER_LAMBDA if opt.default_lam is None else opt.default_lam
    policies.append(StaticLambdaPolicy(name=f"default λ = {default_lam:g}", lam=default_lam))
    if opt.apf:
        policies.append(ClassicAPFPolicy(name="plain APF (no VO)"))
    episodes = evaluate_policies(policies, env_kwargs, seeds, progress=progress)
    rows = summarise(episodes)
    diffs = [paired_difference(episodes, learned.name, c.name) for c in policies[1:]]
    pre = (
        f"`{command}`: {len(seeds)} held-out seeds {seeds[0]}..{seeds[-1]} of scenario `{scenario}`; "
        f"run `{run}` ({cfg['algo']}, {model.num_timesteps} steps). Cells: value [95 % interval]."
    )
    diff_lines = _difference_lines(diffs)
    md, csv_path = write_table(rows, out, stem=stem, preamble=pre)
    write_text_atomic(md, md.read_text() + "\n".join(diff_lines) + "\n")
    ep_path = write_episodes(episodes, out / f"{stem}_episodes.csv")
    meta = {
        "command": command,
        "run": run,
        "which": which,
        "env_kwargs": env_kwargs,
        "seeds": [seeds[0], seeds[-1]],
        "static": static_info,
        "default_lam": default_lam,
        "paired_differences": diffs,
    }
    meta_path = write_text_atomic(out / f"{stem}.json", json.dumps(meta, indent=1, default=str) + "\n")
    written = [md, csv_path, ep_path, meta_path]
    if plot:
        written.append(plot_paths(episodes, plot, out / f"{stem}_paths.png"))
    text = format_table(rows) + "\n" + "\n".join(diff_lines)
    return EvaluationReport("adaptive", text, written, meta)


def evaluate_amortised_run(
    model: Any, cfg: dict[str, Any], report: ReportTarget, options: AmortisedOptions | None = None
) -> EvaluationReport:
    """The amortised mode: the regret of ``model`` (trained on LambdaTuning-v0) on held-out robots."""
    opt = _checked(options, AmortisedOptions)
    run, command, progress = report.run, report.command, report.progress
    stem = report.stem or "amortised"
    out = Path(report.out)
    check_new_files(
        [out / f"{stem}{suffix}" for suffix in (".md", ".csv", "_configs.csv", ".json")],
        overwrite=report.overwrite,
    )
    tuner = AmortisedTuner(model, cfg)
    try:
        seed = AMORTISED_HELD_OUT_SEED if opt.config_seed is None else opt.config_seed
        results, info = evaluate_amortised(
            tuner,
            opt.configs,
            seed=seed,
            resolution=opt.resolution,
            static_configs=opt.static_configs,
            progress=progress,
        )
    finally:
        tuner.close()
    rows = summarise_regret(results)
    scenario = cfg["env_kwargs"].get("scenario", TEST_SCENARIO)
    pre = (
        f"`{command}`: {opt.configs} held-out robot configurations (seed {seed}) on `{scenario}`; run "
        f"`{run}` ({cfg['algo']}, {model.num_timesteps} steps); optimum: Algorithm 2 at resolution "
        f"{opt.resolution}; single static λ = {info['static_lambda']} tuned on {opt.static_configs} training "
        f"configurations (seed {info['static_seed']}). Regret in F = F(λ) − F(λ*), in λ = |λ − λ*|; "
        "the random λ row is the exact expectation over a uniform λ."
    )
    table = format_regret_table(rows)
    md = write_text_atomic(out / f"{stem}.md", pre + "\n\n" + table + "\n")
    csv_path = write_text_atomic(out / f"{stem}.csv", csv_text(rows))
    per = write_text_atomic(out / f"{stem}_configs.csv", csv_text([r.row() for r in results]))
    meta = {"command": command, **info}
    meta_path = write_text_atomic(out / f"{stem}.json", json.dumps(meta, indent=1) + "\n")
    return EvaluationReport("amortised", table, [md, csv_path, per, meta_path], meta)
