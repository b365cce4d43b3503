algo: sac
env_id: vo_gym/LambdaTuning-v0
env_kwargs:
  scenario: paper-a3
  randomize: true
wrappers:
- rescale_action
n_envs: 1
vec_env: dummy
policy: MlpPolicy
total_timesteps: 20000
hyperparams:
  learning_rate: 0.001
  buffer_size: 50000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.0
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs:
    net_arch:
    - 64
    - 64
eval_freq: 2000
n_eval_episodes: 50
eval_seed: 10000
checkpoint_freq: 5000
seed: 0
device: cpu
normalize_reward: false
torch_threads: 1
