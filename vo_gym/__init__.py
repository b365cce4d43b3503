"""vo-gym: artificial potential fields with a virtual obstacle, the paper's fitness, and tuners."""
from .config import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig, StepSizeWarning
from .fitness import FitnessTerms, path_fitness
from .planner import RolloutResult, rollout
from .scenarios import PAPER_SCENARIOS, Scenario, get_scenario, load_scenario

__version__ = "0.1.0"
