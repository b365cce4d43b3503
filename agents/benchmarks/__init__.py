"""Benchmarks of controllers on real worlds.

- :mod:`~vo_gym.agents.benchmarks.barn`: BARN's protocol for the paper's planner (:class:`Protocol`,
  :class:`Controller`), every controller on a set of worlds in one batched call (:func:`run_benchmark`),
  BARN's table and its JSON (:func:`barn_benchmark`, ``vo-gym barn``), the headroom of an adaptive lam
  (:func:`lambda_headroom`), BARN's own DWA log (:func:`dwa_log`);
- :mod:`~vo_gym.agents.benchmarks.report`: the table as text and Markdown, the figure of the paths.
"""

from vo_gym.agents.benchmarks.barn import (
    JACKAL,
    BarnRun,
    Controller,
    Protocol,
    barn_benchmark,
    default_controllers,
    dwa_log,
    lambda_headroom,
    read_tuned,
    run_benchmark,
    summarise,
    write_results,
)

__all__ = [
    "JACKAL",
    "BarnRun",
    "Controller",
    "Protocol",
    "barn_benchmark",
    "default_controllers",
    "dwa_log",
    "lambda_headroom",
    "read_tuned",
    "run_benchmark",
    "summarise",
    "write_results",
]
