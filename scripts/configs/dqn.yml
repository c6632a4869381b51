# rl-zoo3 hyperparameters for DQN on the candidate action: Q-values are the shared per-candidate
# scores (policies.extractors.CandidateDQNPolicy; invalid candidates masked at action selection).
# The replay buffer stores the (R, R, R) grids twice per transition: ~64 KB at R=16, so
# buffer_size 5000 is ~330 MB.
#   python -m rl_zoo3.train --algo dqn --env TactileExploration-v0 --gym-packages tactile_envs \
#       --conf-file scripts/configs/dqn.yml --seed 0 --eval-freq 2000
TactileExploration-v0:
  n_timesteps: 20000
  policy: policies.extractors.CandidateDQNPolicy
  policy_kwargs:
    features_extractor_kwargs: {hidden: 64, context_dim: 64, grid: pool, pool: 2}
  n_envs: 1
  env_kwargs:
    object: [rounded_box, cylinder, torus, teapot]
    R: 16
    K: 32
    touch_budget: 10
    randomize_pose: true
  env_wrapper:
    - tactile_envs.wrappers.EndOnTouchError
    - tactile_envs.wrappers.ScaleReward: {scale: 100.0}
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
