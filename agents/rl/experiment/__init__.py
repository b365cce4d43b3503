"""Learned λ designs over several training seeds, against the best static λ (``vo-gym rl-experiment``).

An experiment trains each *design* (a shipped configuration, :data:`DESIGNS`) on a scenario kind
(``random``, ``moving``) with several training seeds, evaluates every trained seed on *validation*
seeds (for choosing a design) and on *held-out* seeds (for the report; nothing is chosen on them),
measures the two static λ of the tuning harness and of the env grid on the training seeds, and
aggregates across training seeds (:mod:`vo_gym.agents.stats`: interquartile mean and bootstrap
intervals, the paired difference of F against the static λ). The result is
``docs/results/rl-summary.json`` (:func:`build_summary`), from which the tables of ``docs/rl.md`` are
generated (:func:`write_docs`).

The parts, each step resumable:

- :mod:`~vo_gym.agents.rl.experiment.runs`: the designs, the runs ``<root>/<design>/<scenario>/seed<seed>``
  (:func:`train_runs`, at most ``workers`` at a time in spawned processes) and their evaluations
  (:func:`evaluate_runs`, cached in the run directory), and the same for the amortised policy;
- :mod:`~vo_gym.agents.rl.experiment.baselines`: :func:`measure_static`, the static λ on the training
  seeds ``0 .. static_seeds - 1`` and their episodes on both seed sets;
- :mod:`~vo_gym.agents.rl.experiment.summary`: :func:`build_summary` and the choice of a design;
- :mod:`~vo_gym.agents.rl.experiment.report`: the tables of ``docs/rl.md`` and the episodes as CSV;
- :mod:`~vo_gym.agents.rl.experiment.steps`: :func:`run_step`, each step as the command runs it.

Seeds (:mod:`vo_gym.agents.rl.seeds`): training env ``k`` of a run of seed ``s`` starts from scenario
``s + k``; the evaluation callback uses ``eval_seed`` (10 000); static λ are tuned on scenarios
``0 .. 99``; validation seeds start at 500 000, held-out seeds at 1 000 000. :func:`check_seed_sets`
refuses any overlap.
"""

from vo_gym.agents.rl.experiment.baselines import measure_static
from vo_gym.agents.rl.experiment.report import BEGIN, END, copy_episodes, summary_tables, write_docs
from vo_gym.agents.rl.experiment.runs import (
    DESIGNS,
    SCENARIOS,
    Design,
    Experiment,
    amortised_config,
    amortised_dir,
    check_seed_sets,
    evaluate_amortised_runs,
    evaluate_runs,
    run_config,
    run_dir,
    train_amortised,
    train_runs,
)
from vo_gym.agents.rl.experiment.steps import STEPS, run_step
from vo_gym.agents.rl.experiment.summary import (
    FAILURE_SCORE,
    amortised_entry,
    build_summary,
    check_summary,
    choose_design,
    merge_summaries,
    method_entry,
)

__all__ = [
    "DESIGNS",
    "SCENARIOS",
    "Design",
    "Experiment",
    "FAILURE_SCORE",
    "STEPS",
    "run_step",
    "check_seed_sets",
    "run_dir",
    "run_config",
    "train_runs",
    "evaluate_runs",
    "measure_static",
    "method_entry",
    "choose_design",
    "build_summary",
    "check_summary",
    "merge_summaries",
    "summary_tables",
    "write_docs",
    "copy_episodes",
    "BEGIN",
    "END",
    "amortised_dir",
    "amortised_config",
    "train_amortised",
    "evaluate_amortised_runs",
    "amortised_entry",
]
