"""Reinforcement learning with stable-baselines3 on the vo-gym envs (the ``rl`` extra): one import.

The work is split by what it does:

- :mod:`vo_gym.agents.run_config`: the YAML run configurations (shipped ones are package data in
  ``vo_gym/agents/hyperparams/``), their keys and checks, the wrapper names of a configuration;
- :mod:`vo_gym.agents.training`: the envs of a run, :func:`train` with checkpoints, evaluation
  callback and resuming;
- :mod:`vo_gym.agents.policy_io`: saving a policy as ``policy.safetensors`` and loading it without
  unpickling anything (:func:`load_run`);
- :mod:`vo_gym.agents.evaluation` and :mod:`vo_gym.agents.run_evaluation`: the held-out evaluation of
  ``vo-gym evaluate``; :mod:`vo_gym.agents.amortised`: the amortised tuner;
- :mod:`vo_gym.sim.wrappers`: the designs' frame stacking and discrete λ, and the SB3 vector
  versions used with ``vec_env: native``; :mod:`vo_gym.agents.experiment`: designs over training
  seeds against the best static λ (``scripts/rl_experiment.py``).

The wrappers themselves are in :mod:`vo_gym.sim.wrappers`. This module re-exports the names that
callers use most.
"""

from vo_gym.agents.policy_io import (
    PickleRefused,
    export_policy,
    load_model,
    load_policy,
    load_run,
    save_policy,
)
from vo_gym.agents.run_config import (
    ALGOS,
    DEFAULTS,
    OFF_POLICY,
    WRAPPERS,
    apply_overrides,
    config_names,
    load_config,
    validate_config,
)
from vo_gym.agents.training import (
    TrainResult,
    command_line,
    latest_checkpoint,
    make_env,
    make_vec,
    native_vec,
    train,
    versions,
)

__all__ = [
    "ALGOS",
    "OFF_POLICY",
    "DEFAULTS",
    "WRAPPERS",
    "config_names",
    "load_config",
    "validate_config",
    "apply_overrides",
    "make_env",
    "make_vec",
    "native_vec",
    "train",
    "TrainResult",
    "latest_checkpoint",
    "PickleRefused",
    "save_policy",
    "load_policy",
    "load_model",
    "load_run",
    "export_policy",
    "versions",
    "command_line",
]
