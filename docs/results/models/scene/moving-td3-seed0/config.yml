algo: td3
env_id: vo_gym/SceneLambda-v0
env_kwargs:
  scenario: moving
wrappers:
- rescale_action
n_envs: 64
vec_env: native
policy: MlpPolicy
total_timesteps: 6000
hyperparams:
  learning_rate: 0.001
  buffer_size: 6064
  learning_starts: 1024
  batch_size: 256
  gamma: 0.0
  train_freq: 1
  gradient_steps: 16
  action_noise:
    normal: 0.2
  policy_delay: 2
  policy_kwargs:
    net_arch:
    - 64
    - 64
eval_freq: 3000
n_eval_episodes: 50
eval_seed: 10000
checkpoint_freq: 3000
seed: 0
device: cpu
normalize_reward: true
torch_threads: 1
