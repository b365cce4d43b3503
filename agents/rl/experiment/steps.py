"""The experiment's steps as one function, :func:`run_step`: what ``vo-gym rl-experiment STEP`` runs.

=======================  ====================================================================
step                     what it does
=======================  ====================================================================
``static``               the harness' and the env grid's static λ (:func:`measure_static`)
``train``                the designs' runs on a scenario kind (:func:`train_runs`)
``evaluate``             their validation and held-out episodes (:func:`evaluate_runs`)
``amortised-train``      SAC on ``LambdaTuning-v0`` per training seed (:func:`train_amortised`)
``amortised-evaluate``   its regret on held-out robots (:func:`evaluate_amortised_runs`)
``summary``              ``rl-summary.json``, the episodes' CSV files and (``write_docs``) the
                         tables of ``docs/rl.md``, optionally with another budget's runs appended
``scene-train``          per-scene λ: SAC and TD3 on SceneLambda-v0 per scene kind and seed, one
                         run at a time (:func:`~vo_gym.agents.rl.experiment.scene.train_scene_runs`)
``scene-static``         the held-out scenes' grid (the per-scene oracle) and the best static λ
``scene-evaluate``       the per-scene policies on the held-out scenes
``scene-summary``        the ``per_scene_lambda`` section of ``rl-summary.json`` (the others kept)
                         and (``write_docs``) its tables in ``docs/rl.md``
=======================  ====================================================================
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from vo_gym.agents.rl.experiment.baselines import measure_static
from vo_gym.agents.rl.experiment.report import episode_files, summary_tables, write_docs
from vo_gym.agents.rl.experiment.runs import (
    DESIGNS,
    Experiment,
    evaluate_amortised_runs,
    evaluate_runs,
    run_dir,
    train_amortised,
    train_runs,
)
from vo_gym.agents.rl.experiment.summary import build_summary, check_summary, merge_summaries
from vo_gym.core.io import check_new_files, write_text_atomic

__all__ = ["STEPS", "run_step"]

STEPS = (
    "static", "train", "evaluate", "amortised-train", "amortised-evaluate", "summary",
    "scene-train", "scene-static", "scene-evaluate", "scene-summary",
)  # fmt: skip
SCENE_STEPS = ("scene-train", "scene-static", "scene-evaluate", "scene-summary")


def run_step(
    step: str,
    *,
    root: str | Path = "runs/experiment",
    train_seeds: Sequence[int] = (0, 1000, 2000),
    timesteps: int = 500_000,
    n_valid: int = 100,
    n_test: int = 200,
    static_seeds: int = 100,
    vec_env: str = "native",
    overrides: Sequence[str] = (),
    scenario: str = "random",
    designs: Sequence[str] | None = None,
    workers: int = 2,
    out: str | Path = "docs/results/rl-summary.json",
    episodes_dir: str | Path | None = "docs/results/rl",
    extra_root: str | Path | None = None,
    extra_timesteps: int | None = None,
    docs: str | Path | None = None,
    log: Callable[[str], Any] = print,
    overwrite: bool = False,
    progress: bool = False,
    kinds: Sequence[str] | None = None,
    algos: Sequence[str] | None = None,
) -> str:
    """Run ``step`` (one of :data:`STEPS`) of the experiment in ``root``; returns the text to print.

    The settings are :class:`~vo_gym.agents.rl.experiment.Experiment`'s; ``designs`` defaults to
    every design; ``summary`` writes ``out``, the episodes into ``episodes_dir`` and, with ``docs``,
    the tables into that page (``docs/rl.md``); ``extra_root`` appends the runs of another budget
    (``extra_timesteps``) to the summary. Every bad name or number is a one-line ``ValueError``. The
    files of ``summary`` (``out`` and the episodes) replace existing ones only with ``overwrite`` (the
    steps' records in ``root`` are the experiment's own, which it resumes); ``docs`` rewrites the tables
    between the page's markers, as asked. ``progress``: a bar of the runs (trained or evaluated) on stderr.
    The ``scene-*`` steps take ``kinds`` (default every kind of
    :data:`~vo_gym.agents.rl.experiment.scene.SCENE_KINDS`) and ``algos`` (default SAC and TD3); their
    budgets are the shipped configurations' (``overrides`` apply on top); ``scene-summary`` with
    ``extra_root`` adds that root's runs (earlier configurations) as the section's ``earlier`` entry.
    """
    if step not in STEPS:
        raise ValueError(f"step must be one of {', '.join(STEPS)}, got {step!r}")
    designs = list(DESIGNS) if designs is None else list(designs)
    seeds = tuple(train_seeds)

    def experiment(where: str | Path, budget: int) -> Experiment:
        return Experiment(
            root=Path(where),
            train_seeds=seeds,
            timesteps=budget,
            n_valid=n_valid,
            n_test=n_test,
            static_seeds=static_seeds,
            vec_env=vec_env,
            overrides=tuple(overrides),
        )

    exp = experiment(root, timesteps)
    if step in SCENE_STEPS:
        extra = experiment(extra_root, timesteps) if extra_root is not None else None
        return _scene_step(step, exp, kinds, algos, out, docs, log, overwrite, progress, extra)
    for d in designs:
        run_dir(exp, d, scenario, exp.train_seeds[0])  # checks the names before any work
    if step == "static":
        st = measure_static(exp, scenario, log=log)
        return json.dumps({k: st[k]["lambda"] for k in ("harness", "env_grid")})
    if step == "train":
        train_runs(exp, designs, scenario, workers=workers, log=log, progress=progress)
    elif step == "evaluate":
        evaluate_runs(exp, designs, scenario, workers=workers, log=log, progress=progress)
    elif step == "amortised-train":
        train_amortised(exp, workers=workers, log=log, progress=progress)
    elif step == "amortised-evaluate":
        evaluate_amortised_runs(exp, workers=workers, progress=progress)
    else:
        summary = build_summary(exp, designs)
        files: list[tuple[Path, str]] = []
        if extra_root:
            other = experiment(extra_root, extra_timesteps or timesteps)
            summary = merge_summaries(summary, build_summary(other, designs))
            if episodes_dir:
                files += episode_files(other, episodes_dir, designs)
        check_summary(summary)
        kept = _kept_section(Path(out))
        if kept is not None:  # the per-scene section is scene-summary's: a rewritten summary keeps it
            summary["per_scene_lambda"] = kept
        files.insert(0, (Path(out), json.dumps(summary, indent=1) + "\n"))
        if episodes_dir:
            files += episode_files(exp, episodes_dir, designs)
        check_new_files([p for p, _ in files], overwrite=overwrite)
        for p, text in files:
            write_text_atomic(p, text)
        log(
            f"wrote {out}"
            + (f" and {len(files) - 1} episode files into {episodes_dir}" if len(files) > 1 else "")
        )
        if docs:
            write_docs(summary, docs)
            log(f"wrote the tables of {docs}")
        return summary_tables(summary)
    return ""


def _kept_section(out: Path) -> Any:
    """The ``per_scene_lambda`` section of an existing summary ``out``, or None."""
    try:
        data = json.loads(out.read_text())
    except (OSError, ValueError):
        return None
    return data.get("per_scene_lambda") if isinstance(data, dict) else None


def _scene_step(
    step: str,
    exp: Experiment,
    kinds: Sequence[str] | None,
    algos: Sequence[str] | None,
    out: str | Path,
    docs: str | Path | None,
    log: Callable[[str], Any],
    overwrite: bool,
    progress: bool,
    extra: Experiment | None = None,
) -> str:
    from vo_gym.agents.rl.experiment import scene

    runs = scene.SceneRuns(exp, kinds, algos)  # checks the names before any work
    if step == "scene-train":
        scene.train_scene_runs(runs, log=log, progress=progress)
        return ""
    if step == "scene-static":
        for k in runs.kinds:
            scene.measure_scene_static(exp, k, log=log, progress=progress)
        return ""
    if step == "scene-evaluate":
        scene.evaluate_scene_runs(runs, log=log, progress=progress)
        return ""
    section = scene.scene_summary(runs)
    if extra is not None:  # earlier runs of other configurations, kept beside (--extra-root)
        section["earlier"] = {"root": str(extra.root), **scene.scene_summary(runs.of(extra))}
    scene.write_scene_summary(section, out, overwrite=overwrite)
    log(f"wrote the per_scene_lambda section of {out}")
    if docs:
        from vo_gym.agents.rl.experiment.report import write_scene_docs

        write_scene_docs(section, docs)
        log(f"wrote the per-scene tables of {docs}")
    from vo_gym.agents.rl.experiment.report import scene_tables

    return scene_tables(section)
