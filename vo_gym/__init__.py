"""vo-gym: artificial potential fields with a virtual obstacle, the paper's fitness, and tuners.

Importing the package registers the Gymnasium envs ``vo_gym/VirtualObstacle-v0``,
``vo_gym/LambdaTuning-v0`` and ``vo_gym/SceneLambda-v0``.
"""

__version__ = "0.1.0"

from vo_gym.core.algorithm2 import GridBatch, algorithm2_batch
from vo_gym.core.barn import barn_world, read_barn_world
from vo_gym.core.config import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig, StepSizeWarning
from vo_gym.core.fitness import FitnessTerms, FitnessTracker, path_fitness
from vo_gym.core.global_path import GlobalPath, distance_field, lookahead, plan_global_path
from vo_gym.core.maps import OccupancyMap, load_map, map_scenario
from vo_gym.core.planner import (
    BatchResult,
    Reading,
    RolloutResult,
    WorkLimits,
    reroll,
    rollout,
    rollout_batch,
)
from vo_gym.core.scenarios import PAPER_SCENARIOS, Scenario, get_scenario, load_scenario, scenario_set
from vo_gym.sim import envs as _envs  # noqa: E402,F401  (registers the envs)

__all__ = [
    "FieldConfig",
    "FitnessConfig",
    "PlannerConfig",
    "RobotConfig",
    "StepSizeWarning",
    "FitnessTerms",
    "FitnessTracker",
    "path_fitness",
    "Reading",
    "RolloutResult",
    "WorkLimits",
    "reroll",
    "rollout",
    "BatchResult",
    "rollout_batch",
    "algorithm2_batch",
    "GridBatch",
    "PAPER_SCENARIOS",
    "Scenario",
    "get_scenario",
    "load_scenario",
    "scenario_set",
    "barn_world",
    "read_barn_world",
    "OccupancyMap",
    "load_map",
    "map_scenario",
    "GlobalPath",
    "plan_global_path",
    "lookahead",
    "distance_field",
]
