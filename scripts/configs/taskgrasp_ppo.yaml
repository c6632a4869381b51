# PPO on TaskGrasp-v0: choose a representative grasp of the SOM codebook for a mug and
# a task. The observation is small (task one-hot, mug dims, handle direction), so SB3's
# MultiInputPolicy MLP is enough.
#   python scripts/train.py --config scripts/configs/taskgrasp_ppo.yaml --seed 0
TaskGrasp-v0:
  algo: ppo
  n_timesteps: 8000
  policy: MultiInputPolicy
  policy_kwargs:
    net_arch: [64, 64]
  n_envs: 2
  vec_env: subproc
  env_kwargs:
    mugs: training
  eval_env_kwargs:
    mugs: novel
  eval_freq: 1000
  n_eval_episodes: 12
  save_freq: 1000
  final_eval_episodes: 12
  learning_rate: 0.001
  n_steps: 64
  batch_size: 64
  n_epochs: 10
  gamma: 0.0
  ent_coef: 0.01
