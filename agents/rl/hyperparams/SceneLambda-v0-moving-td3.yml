# Per-scene lambda: TD3 on vo_gym/SceneLambda-v0 (one-step episodes: the observation is the robot and its
# first laser scan, the action lambda for the whole path, the reward minus the path's failure score).
# Moving scenes (10 circles, 5 of them moving at up to 0.2 m/s), the paper's first robot; the pymunk
# world makes the paths (VirtualObstacle-v0's native vector env, the laser, lambda fixed per episode).
# See docs/rl.md, "Per-scene lambda".
algo: td3
env_id: vo_gym/SceneLambda-v0
env_kwargs:
  scenario: moving
wrappers: [rescale_action]
# rewards scaled by their running spread (VecNormalize, rewards only; gamma 0: the reward itself): a
# failure scores 1000 to 2000 and a success about 1, and without the scaling the critics (Adam, lr 1e-3)
# had not fitted that range within the budget and the policies ran to lambda 0 or 1 (docs/rl.md)
normalize_reward: true
# 64 native envs: the paths of a step in one batched call. train_freq 1 with gradient_steps 16: one
# gradient step per four transitions (SB3 counts train_freq in vector steps of n_envs transitions).
n_envs: 64
vec_env: native
total_timesteps: 6000   # measured: about 40 s of CPU per run here (docs/rl.md, "Per-scene λ")
eval_freq: 3000
n_eval_episodes: 50
eval_seed: 10000
checkpoint_freq: 3000
seed: 0
hyperparams:
  learning_rate: 1.0e-3
  buffer_size: 6064
  learning_starts: 1024
  batch_size: 256
  gamma: 0.0            # one-step episodes: nothing to discount
  train_freq: 1
  gradient_steps: 16
  action_noise: {normal: 0.2}   # Gaussian exploration, in the [-1, 1] action (0.1 in lambda)
  policy_delay: 2
  policy_kwargs:
    net_arch: [64, 64]
