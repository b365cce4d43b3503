"""Reinforcement learning with stable-baselines3 on the vo-gym envs (the ``rl`` extra).

The work is split by what it does:

- :mod:`~vo_gym.agents.rl.config`: the YAML run configurations of ``vo-gym train`` (the shipped ones
  are package data in ``vo_gym/agents/rl/hyperparams/``), their keys and checks, the wrapper names;
- :mod:`~vo_gym.agents.rl.training`: the envs of a run and :func:`train`, with checkpoints, the
  evaluation callback and resuming; :mod:`~vo_gym.agents.rl.vec_env`: the SB3 ``VecEnv`` over the
  envs' native vector envs (``vec_env: native``);
- :mod:`~vo_gym.agents.rl.policy_files`: a policy saved as ``policy.safetensors`` and loaded without
  unpickling anything (:func:`load_run`), the run's checkpoints;
- evaluation: :mod:`~vo_gym.agents.rl.policies` (who decides λ: a learned policy, a static λ, the
  plain APF), :mod:`~vo_gym.agents.rl.episodes` (their episodes on held-out seeds, the tables),
  :mod:`~vo_gym.agents.rl.static_lambda` (the static λ baselines), :mod:`~vo_gym.agents.stats`
  (confidence intervals), and :mod:`~vo_gym.agents.rl.evaluate`, which is ``vo-gym evaluate``:
  :func:`evaluate_run`;
- :mod:`~vo_gym.agents.rl.amortised`: the amortised tuner (a policy trained on ``LambdaTuning-v0``
  predicts λ for robots it never saw);
- :mod:`~vo_gym.agents.rl.experiment`: the learned designs over training seeds against the best
  static λ (``vo-gym rl-experiment``); :mod:`~vo_gym.agents.rl.seeds`: every seed range.

The env wrappers the configurations name are :mod:`vo_gym.sim.wrappers`. stable-baselines3, torch,
pyyaml and safetensors are imported where they are first needed, so that a missing extra is one line
(:func:`vo_gym.core.extras.require`). This package re-exports the entry points of a run (:data:`__all__`).
"""

from vo_gym.agents.rl.config import DEFAULTS, WRAPPERS, apply_overrides, load_config, validate_config
from vo_gym.agents.rl.evaluate import evaluate_run
from vo_gym.agents.rl.policy_files import load_run
from vo_gym.agents.rl.training import TrainResult, train, train_from_options

#: The entry points of a run: its configuration, training, loading the trained policy, evaluating it
#: (everything else is imported from its module).
__all__ = [
    "DEFAULTS",
    "WRAPPERS",
    "load_config",
    "validate_config",
    "apply_overrides",
    "train",
    "train_from_options",
    "TrainResult",
    "load_run",
    "evaluate_run",
]
