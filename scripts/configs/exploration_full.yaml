# Full config: PPO with the permutation-equivariant candidate scorer, trained on
# built-in shapes; the duck and the real benchmark meshes (the Stanford bunny, Spot, ...) are held out
# for evaluation (scripts/evaluate.py). Four training objects: the env caches 4 MuJoCo scenes
# per process, and a fifth object would rebuild a scene (seconds) on many resets.
# R and K match the evaluation command of docs/results_learned.md.
#   python scripts/train.py --config scripts/configs/exploration_full.yaml --seed 0
# The shipped checkpoint (assets/checkpoints/exploration_ppo.zip) is this config with a shorter
# --n-timesteps (see its manifest for the exact command).
TactileExploration-v0:
  algo: ppo
  n_timesteps: 200000
  policy: CandidateActorCriticPolicy
  policy_kwargs:
    features_extractor_kwargs: {hidden: 64, context_dim: 64, grid: pool, pool: 4}
    vf_arch: [64]
  n_envs: 2
  env_kwargs:
    object: [rounded_box, cylinder, torus, teapot]
    R: 24
    K: 64
    touch_budget: 20
    randomize_pose: true
  reward_scale: 100.0
  eval_freq: 4096
  n_eval_episodes: 4
  save_freq: 4096
  final_eval_episodes: 4
  # PPO hyperparameters
  learning_rate: lin_0.0005
  n_steps: 256
  batch_size: 128
  n_epochs: 5
  gamma: 0.95
  gae_lambda: 0.9
  ent_coef: 0.003
  clip_range: 0.2
  max_grad_norm: 0.5
