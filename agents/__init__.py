"""Tuners of the robot size factor lam (and of the field gains eta, rho0), behind one interface.

- :mod:`vo_gym.core.algorithm2`: the paper's Algorithm 2 (:func:`algorithm2`, :func:`lambda_grid`).
- :mod:`vo_gym.agents.objective`: :class:`Objective`, the paper's fitness over a scenario set for a robot,
  with the tuned parameters and their bounds (:class:`Param`), aggregated by mean or worst case.
- :mod:`vo_gym.agents.base`: the interface (:class:`Tuner`, :class:`TuneResult`, :class:`Trial`) and
  :func:`get_tuner`; one module per tuner:
- :mod:`vo_gym.agents.grid` (Algorithm 2 as a tuner, :class:`GridTuner`), :mod:`vo_gym.agents.ga` (pymoo GA), :mod:`vo_gym.agents.optuna_tuners` (TPE, GP; storage and resume),
  :mod:`vo_gym.agents.cma_tuner` (pycma CMA-ES), :mod:`vo_gym.agents.pareto` (pymoo NSGA-II over (alphapath, d)).
- :mod:`vo_gym.agents.table` (the lam table, local processes or Ray), :mod:`vo_gym.agents.benchmark` (the tuner
  benchmark), :mod:`vo_gym.agents.plots` (figures).

``get_tuner("tpe", seed=0).tune(Objective(("paper-a3",), RobotConfig(0.3, 0.1, 0.113)))``.
"""

from vo_gym.agents.base import Recorder, Trial, Tuner, TuneResult, get_tuner, tuner_names
from vo_gym.agents.grid import GridTuner
from vo_gym.agents.objective import (
    PARAMETERS,
    Evaluations,
    Objective,
    Param,
    build_scenarios,
    lambda_report,
    parse_params,
)

from vo_gym.core.algorithm2 import GridResult, algorithm2, lambda_grid

__all__ = [
    "GridResult",
    "algorithm2",
    "lambda_grid",
    "Objective",
    "Evaluations",
    "Param",
    "PARAMETERS",
    "parse_params",
    "build_scenarios",
    "lambda_report",
    "Tuner",
    "TuneResult",
    "Trial",
    "Recorder",
    "GridTuner",
    "get_tuner",
    "tuner_names",
]
