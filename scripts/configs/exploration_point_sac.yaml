# SAC on the continuous "point" action: the target is a point of the region in
# normalised coordinates, projected by the env to the nearest estimated-surface point. The
# CandidateSetExtractor with include_scores=false gives a permutation-invariant summary of the
# candidate set + grids as the input of SAC's actor and critic MLPs.
#   python scripts/train.py --config scripts/configs/exploration_point_sac.yaml --seed 0
TactileExploration-v0:
  algo: sac
  n_timesteps: 20000
  policy: MultiInputPolicy
  policy_kwargs:
    features_extractor_class: CandidateSetExtractor
    features_extractor_kwargs: {hidden: 64, context_dim: 64, grid: pool, pool: 2, include_scores: false}
    net_arch: [64, 64]
  n_envs: 1
  env_kwargs:
    object: [rounded_box, cylinder, torus, teapot]
    action_type: point
    R: 16
    K: 32
    touch_budget: 10
    randomize_pose: true
  reward_scale: 100.0
  eval_freq: 2000
  n_eval_episodes: 4
  save_freq: 5000
  final_eval_episodes: 4
  # SAC hyperparameters (the replay buffer holds two R^3 grids per transition: ~64 KB at R=16)
  learning_rate: 0.0003
  buffer_size: 5000
  learning_starts: 500
  batch_size: 64
  train_freq: 1
  gradient_steps: 1
  gamma: 0.9
  tau: 0.01
  ent_coef: auto
