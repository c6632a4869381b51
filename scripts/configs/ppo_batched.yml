# rl-zoo3 hyperparameters for PPO on the batched TactileExploration-v0 (16 envs stepped as one
# Gymnasium VectorEnv, tactile_envs.envs.tactile_exploration_vector). rl-zoo3 keys a file's
# entries by env id, so the batched setting is a file of its own with the same env id as ppo.yml.
#
#   python -m rl_zoo3.train --algo ppo --env TactileExploration-v0 --gym-packages tactile_envs \
#       --conf-file scripts/configs/ppo_batched.yml --seed 0 --eval-freq 16384 \
#       --eval-env-kwargs object:"'suite:val'" R:24 K:64 touch_budget:40 randomize_pose:True \
#       metric_points:1000
#   python scripts/train.py --env TactileExploration-v0 --conf-file scripts/configs/ppo_batched.yml
#
# How the batched env is chosen: a hyperparameter file can choose no vec env class in rl-zoo3
# 2.9.2 (--vec-env knows dummy and subproc only; ExperimentManager.default_vec_env_cls is a class
# attribute, set by scripts/train.py --batched), but it can name a vec_env_wrapper: rl-zoo3 builds
# its DummyVecEnv of n_envs single envs (milliseconds each after the first), and batched_vec_env
# reads their env kwargs and wrappers, closes them and returns the batched env wrapped for SB3
# (tactile_envs.envs.sb3_vec_env.SB3VecEnv). vectorization_mode: auto keeps rl-zoo3's DummyVecEnv,
# with a warning, while TactileExploration-v0 has no vector_entry_point registered;
# vector_entry_point insists on the batched env, sync runs a SyncVectorEnv of single envs.
#
# env_wrapper is translated, not applied per env: ScaleReward becomes the batched env's reward
# scale (episode returns in the logs stay unscaled, as with ppo.yml's Monitor); EndOnTouchError
# needs no wrapper: the batched env itself ends an episode whose step raised (truncated, reward 0,
# info["error"]), for the unexecutable approach as for any other exception.
TactileExploration-v0:
  n_timesteps: 200000
  policy: policies.extractors.CandidateActorCriticPolicy
  policy_kwargs:
    features_extractor_kwargs: {hidden: 64, context_dim: 64, grid: pool, pool: 4}
    vf_arch: [64]
  n_envs: 16
  env_kwargs:
    object: suite:train
    R: 24
    K: 64
    touch_budget: 40
    randomize_pose: true
    metric_points: 1000
  env_wrapper:
    - tactile_envs.wrappers.EndOnTouchError
    # clip: the rare step whose estimate loses or regains its surface (reward ~ +-0.8, one
    # bounding-box diagonal; median |r| 1e-4) would dominate the value loss (tactile_envs.wrappers)
    - tactile_envs.wrappers.ScaleReward: {scale: 100.0, clip: 0.05}
  vec_env_wrapper:
    - tactile_envs.envs.sb3_vec_env.batched_vec_env: {vectorization_mode: auto}
  learning_rate: lin_0.0005
  # 16 envs x 128 steps = 2048 transitions per update (ppo.yml: 2 x 256 = 512)
  n_steps: 128
  batch_size: 256
  n_epochs: 5
  gamma: 0.95
  gae_lambda: 0.9
  ent_coef: 0.003
  clip_range: 0.2
  max_grad_norm: 0.5
