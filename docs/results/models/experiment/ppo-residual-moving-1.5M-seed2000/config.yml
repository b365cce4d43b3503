algo: ppo
env_id: vo_gym/VirtualObstacle-v0
env_kwargs:
  scenario: moving
  n_obstacles: 10
wrappers:
- fitness_reward:
    unreached_penalty: 100.0
- collision_penalty:
    penalty: 200.0
- residual_lambda:
    base: 0.2
    scale: 0.5
n_envs: 8
vec_env: native
policy: MlpPolicy
total_timesteps: 1500000
hyperparams:
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: -2.0
eval_freq: 200000
n_eval_episodes: 50
eval_seed: 10000
checkpoint_freq: 100000
seed: 2000
device: cpu
normalize_reward: true
torch_threads: 1
