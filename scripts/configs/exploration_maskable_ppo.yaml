# sb3-contrib MaskablePPO with the candidate scorer: masks come from env.action_masks() (as well
# as inside the network). Same settings as exploration_smoke.yaml otherwise.
#   python scripts/train.py --config scripts/configs/exploration_maskable_ppo.yaml --seed 0
TactileExploration-v0:
  algo: maskable_ppo
  n_timesteps: 20000
  policy: MaskableCandidateActorCriticPolicy
  policy_kwargs:
    features_extractor_kwargs: {hidden: 64, context_dim: 64, grid: pool, pool: 2}
    vf_arch: [64]
  n_envs: 2
  env_kwargs:
    object: [rounded_box, cylinder, torus, teapot]
    R: 16
    K: 32
    touch_budget: 10
    randomize_pose: true
  reward_scale: 100.0
  eval_freq: 2048
  n_eval_episodes: 4
  save_freq: 4096
  final_eval_episodes: 4
  # MaskablePPO hyperparameters
  learning_rate: 0.0005
  n_steps: 128
  batch_size: 64
  n_epochs: 5
  gamma: 0.95
  gae_lambda: 0.9
  ent_coef: 0.003
