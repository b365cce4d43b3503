"""The experiment's summary, ``docs/results/rl-summary.json``: every design against the static λ, per
training seed and aggregated across seeds.

:func:`build_summary` reads the cached evaluations (complete runs only, of the policy a run holds)
and the static λ, and aggregates with :mod:`vo_gym.agents.stats`: the interquartile mean of F
(failures scored :data:`FAILURE_SCORE`), rates, and the paired difference of F against each static
λ, with stratified bootstrap intervals over training seeds and held-out seeds.
:func:`choose_design` picks a design on the validation seeds only; :func:`amortised_entry` gives the
amortised tuner's regret; :func:`merge_summaries` appends another budget's runs.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vo_gym.agents.rl.experiment.runs import (
    DESIGNS,
    SCENARIOS,
    Experiment,
    amortised_dir,
    get_design,
    is_complete,
    run_config,
    run_dir,
)
from vo_gym.agents.rl.policy_files import policy_steps
from vo_gym.agents.stats import iqm, paired_difference_ci, stratified_bootstrap_ci
from vo_gym.core.algorithm2 import DEFAULT_FAILURE_PENALTY

__all__ = [
    "FAILURE_SCORE",
    "load_evaluations",
    "method_entry",
    "choose_design",
    "build_summary",
    "check_summary",
    "merge_summaries",
    "amortised_entry",
]

FAILURE_SCORE = DEFAULT_FAILURE_PENALTY
"""The score of an episode that did not reach the goal, in the interquartile mean of F (the harness' failure
penalty, :data:`vo_gym.core.algorithm2.DEFAULT_FAILURE_PENALTY`, 1000): worse than any reached path."""


def load_evaluations(exp: Experiment, design: str, scenario: str, split: str) -> list[dict[str, Any]]:
    """The cached evaluations of the design's seeds on ``split`` (complete runs only)."""
    out = []
    for seed in exp.train_seeds:
        run = run_dir(exp, design, scenario, seed)
        p = run / f"eval-{split}.json"
        if p.is_file():
            rec = json.loads(p.read_text())
            steps = policy_steps(run / "policy.safetensors")
            if steps is not None and (
                rec.get("num_timesteps") != steps
                or not is_complete(run, run_config(exp, design, scenario, seed))
            ):
                continue  # an evaluation of another policy, or a run short of this experiment's budget
            if rec.get("seeds") == exp.seeds(split):
                rec["train_seed"] = seed
                out.append(rec)
    return out


def _f_scores(episodes: Sequence[Mapping[str, Any]]) -> np.ndarray:
    return np.array([e["fitness"] if e["reached"] else FAILURE_SCORE for e in episodes], dtype=np.float64)


def _rates(episodes: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    n = len(episodes)
    reached = [e["fitness"] for e in episodes if e["reached"]]
    return {
        "episodes": n,
        "success": sum(e["reached"] for e in episodes) / n,
        "collision": sum(e["collided"] for e in episodes) / n,
        "timeout": sum((not e["reached"]) and not e["collided"] for e in episodes) / n,
        "margin_violation": sum(e["min_safe"] < 0 for e in episodes) / n,
        "mean_F": float(np.mean(reached)) if reached else None,
        "mean_lambda": float(np.mean([e["mean_lambda"] for e in episodes if e["mean_lambda"] is not None])),
    }


def _paired_matrix(
    runs: Sequence[Sequence[Mapping[str, Any]]], static: Sequence[Mapping[str, Any]]
) -> np.ndarray:
    """``F(run r, seed s) - F(static, seed s)`` where both reached, NaN elsewhere (runs x seeds)."""
    fs = np.array([e["fitness"] if e["reached"] else np.nan for e in static], dtype=np.float64)
    out = np.full((len(runs), len(static)), np.nan)
    for r, eps in enumerate(runs):
        fr = np.array([e["fitness"] if e["reached"] else np.nan for e in eps], dtype=np.float64)
        out[r] = fr - fs
    return out


def _paired(
    runs: Sequence[Sequence[Mapping[str, Any]]], static: Sequence[Mapping[str, Any]], n_boot: int
) -> dict[str, Any]:
    m = _paired_matrix(runs, static)
    ok = np.isfinite(m)
    out = {
        "pairs": int(ok.sum()),
        "learned_lower": int(np.sum(m[ok] < 0)),
        "learned_higher": int(np.sum(m[ok] > 0)),
    }
    if not ok.any():
        return {**out, "mean": None, "lo": None, "hi": None}
    mean, lo, hi = paired_difference_ci(m, n_boot=n_boot, seed=0)
    return {**out, "mean": mean, "lo": lo, "hi": hi}


def _aggregate(runs: Sequence[Sequence[Mapping[str, Any]]], n_boot: int) -> dict[str, Any]:
    """IQM of F (failures scored :data:`FAILURE_SCORE`) over runs x seeds with a stratified bootstrap
    interval; the mean of each rate over the runs with a bootstrap interval over the runs and seeds."""
    scores = np.stack([_f_scores(eps) for eps in runs])
    agg: dict[str, Any] = {"runs": len(runs)}
    v, lo, hi = stratified_bootstrap_ci(scores, iqm, n_boot=n_boot, seed=0)
    agg["iqm_F"] = {"value": v, "lo": lo, "hi": hi}
    for key in ("reached", "collided"):
        m = np.stack([[float(e[key]) for e in eps] for eps in runs])
        v, lo, hi = stratified_bootstrap_ci(m, lambda x: float(np.mean(x)), n_boot=n_boot, seed=0)
        agg["success" if key == "reached" else "collision"] = {"value": v, "lo": lo, "hi": hi}
    per_seed = [_rates(eps)["mean_F"] for eps in runs]
    finite = [x for x in per_seed if x is not None]
    agg["mean_F_over_seeds"] = float(np.mean(finite)) if finite else None
    agg["iqm_mean_F_over_seeds"] = iqm(np.array(finite)) if finite else None
    return agg


def _static_entry(static: Mapping[str, Any], which: str, split: str) -> dict[str, Any]:
    eps = static[which][split]
    r = _rates(eps)
    return {
        "scenario": static["scenario"],
        "lambda": static[which]["lambda"],
        "source": which,
        "success": r["success"],
        "collision": r["collision"],
        "mean_F": r["mean_F"],
        "timeout": r["timeout"],
        "margin_violation": r["margin_violation"],
        "iqm_F": float(iqm(_f_scores(eps))),
        "episodes": r["episodes"],
    }


def _wall(run: Path) -> dict[str, Any]:
    p = run / "summary.json"
    if not p.is_file():
        return {}
    sessions = json.loads(p.read_text())
    steps = sum(s["num_timesteps"] - s["started_at_step"] for s in sessions)
    wall = sum(s["wall_time_s"] for s in sessions)
    return {
        "train_steps": int(sessions[-1]["num_timesteps"]),
        "wall_time_s": round(wall, 1),
        "s_per_million_steps": round(wall / steps * 1e6, 1) if steps else None,
        "sessions": len(sessions),
    }


def method_entry(
    exp: Experiment, design: str, scenario: str, static: Mapping[str, Any]
) -> dict[str, Any] | None:
    """The summary's entry of one design on one scenario kind (None if no seed is evaluated)."""
    test = load_evaluations(exp, design, scenario, "test")
    valid = {r["train_seed"]: r for r in load_evaluations(exp, design, scenario, "valid")}
    if not test:
        return None
    cfg = run_config(exp, design, scenario, exp.train_seeds[0])
    seeds = []
    for rec in test:
        s = rec["train_seed"]
        eps = rec["episodes"]
        entry = {"seed": s, **_rates(eps)}
        entry["vs_env_grid"] = _paired([eps], static["env_grid"]["test"], exp.n_boot)
        entry["vs_harness"] = _paired([eps], static["harness"]["test"], exp.n_boot)
        if s in valid:
            v = valid[s]["episodes"]
            entry["valid"] = {
                **_rates(v),
                "vs_env_grid": _paired([v], static["env_grid"]["valid"], exp.n_boot),
            }
        entry.update(_wall(run_dir(exp, design, scenario, s)))
        seeds.append(entry)
    runs = [rec["episodes"] for rec in test]
    out = {
        "name": design,
        "label": get_design(design).label,
        "scenario": scenario,
        "config": get_design(design).config,
        "algo": cfg["algo"],
        "vec_env": cfg["vec_env"],
        "n_envs": cfg["n_envs"],
        "timesteps": cfg["total_timesteps"],
        "seeds": seeds,
        "aggregate": {
            **_aggregate(runs, exp.n_boot),
            "vs_env_grid": _paired(runs, static["env_grid"]["test"], exp.n_boot),
            "vs_harness": _paired(runs, static["harness"]["test"], exp.n_boot),
        },
    }
    if len(valid) == len(test):
        vruns = [valid[r["train_seed"]]["episodes"] for r in test]
        out["valid_aggregate"] = {
            **_aggregate(vruns, exp.n_boot),
            "vs_env_grid": _paired(vruns, static["env_grid"]["valid"], exp.n_boot),
        }
    walls = [s["s_per_million_steps"] for s in seeds if s.get("s_per_million_steps")]
    out["s_per_million_steps"] = round(float(np.mean(walls)), 1) if walls else None
    return out


def choose_design(methods: Sequence[Mapping[str, Any]], static_valid_collision: float) -> str | None:
    """The design chosen on the VALIDATION seeds: the lowest mean paired difference of F against the
    env grid's static λ among the designs whose mean collision rate is no higher than the static λ's;
    if none is that safe, the one with the fewest collisions. None if no design has validation results."""
    cands = [
        m
        for m in methods
        if "valid_aggregate" in m and m["valid_aggregate"]["vs_env_grid"]["mean"] is not None
    ]
    if not cands:
        return None
    safe = [m for m in cands if m["valid_aggregate"]["collision"]["value"] <= static_valid_collision + 1e-12]
    if safe:
        return min(safe, key=lambda m: m["valid_aggregate"]["vs_env_grid"]["mean"])["name"]
    return min(cands, key=lambda m: m["valid_aggregate"]["collision"]["value"])["name"]


def build_summary(exp: Experiment, designs: Sequence[str] | None = None) -> dict[str, Any]:
    """``rl-summary.json``: ``methods`` (per design and scenario kind, per training seed and aggregated)
    and ``static`` (the env grid's best static λ per scenario kind, on the held-out seeds), plus the
    harness' λ, the chosen design and the settings."""
    designs = list(designs or DESIGNS)
    methods, static_rows, harness_rows, chosen = [], [], [], {}
    for scenario in SCENARIOS:
        path = exp.root / f"static-{scenario}.json"
        if not path.is_file():
            continue
        static = json.loads(path.read_text())
        entry = _static_entry(static, "env_grid", "test")
        entry["train_grid"] = static["env_grid"]["grid"]
        entry["valid"] = _static_entry(static, "env_grid", "valid")
        static_rows.append(entry)
        h = _static_entry(static, "harness", "test")
        h["train"] = {k: static["harness"][k] for k in ("train_success", "train_collision", "train_score")}
        h["valid"] = _static_entry(static, "harness", "valid")
        harness_rows.append(h)
        ms = [m for m in (method_entry(exp, d, scenario, static) for d in designs) if m is not None]
        methods.extend(ms)
        if scenario == "random":
            chosen["random"] = choose_design(ms, entry["valid"]["collision"])
    amortised = amortised_entry(exp)
    return {
        "methods": methods,
        "static": static_rows,
        **({"amortised": amortised} if amortised else {}),
        "static_harness": harness_rows,
        "chosen_design": chosen,
        "settings": {
            "train_seeds": list(exp.train_seeds),
            "timesteps": exp.timesteps,
            "valid_seeds": [exp.valid_seeds[0], exp.valid_seeds[-1]],
            "test_seeds": [exp.test_seeds[0], exp.test_seeds[-1]],
            "static_seeds": [0, exp.static_seeds - 1],
            "failure_score": FAILURE_SCORE,
            "n_boot": exp.n_boot,
            "vec_env": exp.vec_env,
            "overrides": list(exp.overrides),
        },
    }


def check_summary(summary: Mapping[str, Any]) -> None:
    """Raise ``ValueError`` unless ``summary`` has the keys of ``rl-summary.json``."""
    if not isinstance(summary, Mapping) or not {"methods", "static"} <= set(summary):
        raise ValueError("summary must be a mapping with 'methods' and 'static'")
    for m in summary["methods"]:
        for k in ("name", "scenario", "seeds"):
            if k not in m:
                raise ValueError(f"method entry without {k!r}: {sorted(m)}")
        for s in m["seeds"]:
            for k in ("seed", "success", "collision", "mean_F"):
                if k not in s:
                    raise ValueError(f"seed entry of {m['name']} without {k!r}")
    for s in summary["static"]:
        for k in ("scenario", "lambda", "success", "collision", "mean_F"):
            if k not in s:
                raise ValueError(f"static entry without {k!r}")
    kinds = [s["scenario"] for s in summary["static"]]
    if len(set(kinds)) != len(kinds):
        raise ValueError(f"static must have one entry per scenario kind, got {kinds}")


def merge_summaries(main: Mapping[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    """``main`` with the methods of ``extra`` (another budget of the same designs) appended, and the
    design ``extra`` would choose on its validation seeds (``chosen_design_<steps>``)."""
    out = dict(main)
    out["methods"] = [*main["methods"], *extra["methods"]]
    steps = extra.get("settings", {}).get("timesteps")
    chosen = dict(main.get("chosen_design", {}))
    for k, v in extra.get("chosen_design", {}).items():
        if "@" not in k:
            chosen[f"{k}@{steps}"] = v
    out["chosen_design"] = chosen
    out["settings"] = {**main.get("settings", {}), "extra_budgets": [steps]}
    return out


def amortised_entry(exp: Experiment) -> dict[str, Any] | None:
    """Regret of the amortised policy per training seed and across seeds (IQM and mean of the regret
    in F over seeds x configurations with the stratified bootstrap), and of the baselines."""
    recs = []
    for seed in exp.train_seeds:
        p = amortised_dir(exp, seed) / "eval-amortised.json"
        if p.is_file():
            recs.append((seed, json.loads(p.read_text())))
    if not recs:
        return None
    methods = [
        k[len("regret_fitness[") : -1] for k in recs[0][1]["configs"][0] if k.startswith("regret_fitness[")
    ]
    n = min(len(r["configs"]) for _, r in recs)
    out: dict[str, Any] = {"n_configs": n, "seeds": [], "aggregate": {}}
    for seed, r in recs:
        rows = r["configs"][:n]
        entry: dict[str, Any] = {"seed": seed, "static_lambda": r["info"]["static_lambda"]}
        for m in methods:
            rf = np.array([c[f"regret_fitness[{m}]"] for c in rows])
            rl = np.array([c[f"regret_lam[{m}]"] for c in rows])
            entry[m] = {
                "mean_regret_F": float(rf.mean()),
                "median_regret_F": float(np.median(rf)),
                "iqm_regret_F": iqm(rf),
                "mean_regret_lam": float(rl.mean()),
                "success": float(np.mean([c[f"success[{m}]"] for c in rows])),
            }
        entry.update(_wall(amortised_dir(exp, seed)))
        out["seeds"].append(entry)
    for m in methods:
        rf = np.stack([[c[f"regret_fitness[{m}]"] for c in r["configs"][:n]] for _, r in recs])
        rl = np.stack([[c[f"regret_lam[{m}]"] for c in r["configs"][:n]] for _, r in recs])
        succ = np.stack([[float(c[f"success[{m}]"]) for c in r["configs"][:n]] for _, r in recs])
        agg = {}
        for key, mat, stat in (
            ("iqm_regret_F", rf, iqm),
            ("mean_regret_F", rf, lambda x: float(np.mean(x))),
            ("mean_regret_lam", rl, lambda x: float(np.mean(x))),
            ("success", succ, lambda x: float(np.mean(x))),
        ):
            v, lo, hi = stratified_bootstrap_ci(mat, stat, n_boot=exp.n_boot, seed=0)
            agg[key] = {"value": v, "lo": lo, "hi": hi}
        agg["median_regret_F"] = float(np.median(rf))
        out["aggregate"][m] = agg
    static = "static λ (training configs)"
    if "amortised" in methods and static in methods:
        d = np.stack(
            [[c["fitness[amortised]"] - c[f"fitness[{static}]"] for c in r["configs"][:n]] for _, r in recs]
        )
        v, lo, hi = paired_difference_ci(d, n_boot=exp.n_boot, seed=0)
        out["amortised_minus_static_F"] = {
            "mean": v,
            "lo": lo,
            "hi": hi,
            "amortised_lower": int(np.sum(d < 0)),
            "amortised_higher": int(np.sum(d > 0)),
            "pairs": int(d.size),
        }
    return out
