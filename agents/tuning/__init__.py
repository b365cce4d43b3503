"""Tuning the robot size factor λ (and the field gains η, ρ0) offline: the objective, the tuners, the λ table.

- :mod:`~vo_gym.agents.tuning.objective`: :class:`Objective`, the paper's fitness over a scenario set
  for a robot, with the tuned parameters and their bounds (:class:`Param`), by mean or worst case, and
  :class:`DriveObjective`, the same for the differential-drive robot under the APF or DWA;
- :mod:`~vo_gym.agents.tuning.base`: the tuner interface (:class:`Tuner`, :class:`TuneResult`,
  :class:`Trial`, :class:`Recorder`) and :func:`get_tuner`;
- one module per tuner: :mod:`~vo_gym.agents.tuning.grid` (the paper's Algorithm 2, ``grid``),
  :mod:`~vo_gym.agents.tuning.ga` (pymoo's GA, ``ga``), :mod:`~vo_gym.agents.tuning.tpe` and
  :mod:`~vo_gym.agents.tuning.gp` (Optuna, ``tpe``, ``gp``; a study with storage and resume, in
  :mod:`~vo_gym.agents.tuning._optuna`), :mod:`~vo_gym.agents.tuning.cmaes` (pycma, ``cma``),
  :mod:`~vo_gym.agents.tuning.nsga2` (pymoo's NSGA-II over (alphapath, d), ``nsga2``);
- :mod:`~vo_gym.agents.tuning.table`: the λ table over robot configurations (its files:
  :mod:`~vo_gym.agents.tuning.journal`); :mod:`~vo_gym.agents.tuning.benchmark`: the tuner
  benchmark; :mod:`~vo_gym.agents.tuning.plots`: their figures.

The optional libraries (optuna, pymoo, cma: the ``tune`` extra) are imported when a tuner first
needs them, so importing this package costs NumPy and the core only.
"""

from vo_gym.agents.tuning.base import (
    TUNERS,
    BudgetExhausted,
    History,
    Recorder,
    Trial,
    Tuner,
    TuneResult,
    get_tuner,
    tuner_names,
)
from vo_gym.agents.tuning.benchmark import run_benchmark
from vo_gym.agents.tuning.cmaes import CMATuner
from vo_gym.agents.tuning.ga import GATuner
from vo_gym.agents.tuning.gp import GPTuner
from vo_gym.agents.tuning.grid import GridTuner
from vo_gym.agents.tuning.journal import read_rows
from vo_gym.agents.tuning.nsga2 import NSGA2Tuner, pareto_front
from vo_gym.agents.tuning.objective import (
    PARAMETERS,
    DriveObjective,
    Evaluations,
    Objective,
    Param,
    build_scenarios,
    lambda_report,
    make_robot,
    parse_bounds,
    parse_params,
)
from vo_gym.agents.tuning.table import TableSpec, make_table, parse_values
from vo_gym.agents.tuning.tpe import TPETuner

__all__ = [
    "Objective",
    "DriveObjective",
    "Evaluations",
    "Param",
    "PARAMETERS",
    "parse_params",
    "parse_bounds",
    "build_scenarios",
    "make_robot",
    "lambda_report",
    "Tuner",
    "TuneResult",
    "Trial",
    "History",
    "Recorder",
    "BudgetExhausted",
    "TUNERS",
    "get_tuner",
    "tuner_names",
    "GridTuner",
    "GATuner",
    "TPETuner",
    "GPTuner",
    "CMATuner",
    "NSGA2Tuner",
    "pareto_front",
    "TableSpec",
    "make_table",
    "parse_values",
    "read_rows",
    "run_benchmark",
]
