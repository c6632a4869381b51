# DQN on the candidate action: Q-values are the shared per-candidate scores
# (policies.extractors.CandidateDQNPolicy; invalid candidates masked at action selection).
# The replay buffer stores the (R, R, R) grids twice per transition: ~64 KB at R=16, so
# buffer_size 5000 is ~330 MB.
#   python scripts/train.py --config scripts/configs/exploration_dqn.yaml --seed 0
TactileExploration-v0:
  algo: dqn
  n_timesteps: 20000
  policy: CandidateDQNPolicy
  policy_kwargs:
    features_extractor_kwargs: {hidden: 64, context_dim: 64, grid: pool, pool: 2}
  n_envs: 1
  env_kwargs:
    object: [rounded_box, cylinder, torus, teapot]
    R: 16
    K: 32
    touch_budget: 10
    randomize_pose: true
  reward_scale: 100.0
  eval_freq: 2000
  n_eval_episodes: 4
  save_freq: 5000
  final_eval_episodes: 4
  # DQN hyperparameters
  learning_rate: 0.0005
  buffer_size: 5000
  learning_starts: 500
  batch_size: 64
  train_freq: 4
  gradient_steps: 1
  target_update_interval: 500
  gamma: 0.9
  exploration_fraction: 0.3
  exploration_final_eps: 0.05
