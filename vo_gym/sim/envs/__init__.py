"""Gymnasium environments, registered under the ``vo_gym/`` namespace when ``vo_gym`` is imported.

- ``vo_gym/VirtualObstacle-v0``: :class:`vo_gym.sim.envs.virtual_obstacle.VirtualObstacleEnv`, a disc robot
  in a pymunk world steered by the APF + virtual obstacle controller; the action is lam. Its native
  vector env, :class:`vo_gym.sim.envs.vector.VirtualObstacleVectorEnv`, is the ``vector_entry_point``:
  ``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point", **kwargs)``.
- ``vo_gym/LambdaTuning-v0``: :class:`vo_gym.sim.envs.lambda_tuning.LambdaTuningEnv`, one-step episodes:
  the action is lam, the reward minus the paper's fitness of the whole path.
- ``vo_gym/SceneLambda-v0``: :class:`vo_gym.sim.envs.scene_lambda.SceneLambdaEnv`, one-step episodes on the
  scenes of ``VirtualObstacle-v0``: the observation is the robot and its first laser scan, the action lam, the
  reward minus the failure score of the whole path; its native vector env is
  :class:`vo_gym.sim.envs.scene_lambda.SceneLambdaVectorEnv`.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry


def register_envs() -> None:
    """Register the envs (idempotent)."""
    if "vo_gym/VirtualObstacle-v0" not in registry:
        register(
            id="vo_gym/VirtualObstacle-v0",
            entry_point="vo_gym.sim.envs.virtual_obstacle:VirtualObstacleEnv",
            vector_entry_point="vo_gym.sim.envs.vector:VirtualObstacleVectorEnv",
        )
    if "vo_gym/LambdaTuning-v0" not in registry:
        register(
            id="vo_gym/LambdaTuning-v0",
            entry_point="vo_gym.sim.envs.lambda_tuning:LambdaTuningEnv",
            vector_entry_point="vo_gym.sim.envs.lambda_tuning:LambdaTuningVectorEnv",
        )
    if "vo_gym/SceneLambda-v0" not in registry:
        register(
            id="vo_gym/SceneLambda-v0",
            entry_point="vo_gym.sim.envs.scene_lambda:SceneLambdaEnv",
            vector_entry_point="vo_gym.sim.envs.scene_lambda:SceneLambdaVectorEnv",
        )


register_envs()
