# Smoke config: PPO with the permutation-equivariant candidate scorer on one object.
# Trains in ~2 minutes on a loaded 2-core machine; tests/test_learned_train.py checks that the
# result beats a random policy on its training object.
#   python scripts/train.py --config scripts/configs/exploration_smoke.yaml --seed 0
TactileExploration-v0:
  algo: ppo
  n_timesteps: 2048
  policy: CandidateActorCriticPolicy
  policy_kwargs:
    features_extractor_kwargs: {hidden: 32, context_dim: 32, grid: pool, pool: 2}
    vf_arch: [32]
  n_envs: 2
  env_kwargs:
    object: rounded_box
    R: 16
    K: 32
    touch_budget: 8
    randomize_pose: true
  reward_scale: 100.0
  eval_freq: 1024
  n_eval_episodes: 2
  save_freq: 1024
  final_eval_episodes: 3
  # PPO hyperparameters
  learning_rate: 0.001
  n_steps: 128
  batch_size: 64
  n_epochs: 5
  gamma: 0.9
  gae_lambda: 0.9
  ent_coef: 0.0
  clip_range: 0.2
