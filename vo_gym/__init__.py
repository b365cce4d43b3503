"""vo-gym: artificial potential fields with a virtual obstacle, the paper's fitness, and tuners.

Importing the package registers the Gymnasium envs ``vo_gym/VirtualObstacle-v0`` and
``vo_gym/LambdaTuning-v0``.
"""

__version__ = "0.1.0"

from . import envs as _envs  # noqa: E402,F401  (registers the envs)
from .config import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig, StepSizeWarning
from .fitness import FitnessTerms, FitnessTracker, path_fitness
from .planner import RolloutResult, rollout
from .scenarios import PAPER_SCENARIOS, Scenario, get_scenario, load_scenario

__all__ = [
    "FieldConfig",
    "FitnessConfig",
    "PlannerConfig",
    "RobotConfig",
    "StepSizeWarning",
    "FitnessTerms",
    "FitnessTracker",
    "path_fitness",
    "RolloutResult",
    "rollout",
    "PAPER_SCENARIOS",
    "Scenario",
    "get_scenario",
    "load_scenario",
]
