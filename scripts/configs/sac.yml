# rl-zoo3 hyperparameters for SAC on the continuous "point" action: the target is a point of the
# region in normalised coordinates, projected by the env to the nearest estimated-surface point.
# The CandidateSetExtractor with include_scores=False gives a permutation-invariant summary of the
# candidate set + grids as the input of SAC's actor and critic MLPs. rl-zoo3 evaluates a
# policy_kwargs string, so the extractor class is named through rl-zoo3's get_class_by_name.
# The replay buffer holds two R^3 grids per transition (~64 KB at R=16).
#   python -m rl_zoo3.train --algo sac --env TactileExploration-v0 --gym-packages tactile_envs \
#       --conf-file scripts/configs/sac.yml --seed 0 --eval-freq 2000
TactileExploration-v0:
  n_timesteps: 20000
  policy: MultiInputPolicy
  policy_kwargs: "dict(
    features_extractor_class=get_class_by_name('policies.extractors.CandidateSetExtractor'),
    features_extractor_kwargs=dict(hidden=64, context_dim=64, grid='pool', pool=2,
                                   include_scores=False),
    net_arch=[64, 64])"
  n_envs: 1
  env_kwargs:
    object: [rounded_box, cylinder, torus, teapot]
    action_type: point
    R: 16
    K: 32
    touch_budget: 10
    randomize_pose: true
  env_wrapper:
    - tactile_envs.wrappers.EndOnTouchError
    - tactile_envs.wrappers.ScaleReward: {scale: 100.0}
  learning_rate: 0.0003
  buffer_size: 5000
  learning_starts: 500
  batch_size: 64
  train_freq: 1
  gradient_steps: 1
  gamma: 0.9
  tau: 0.01
  ent_coef: auto
