# Smoke settings of scripts/configs/ppo.yml: the same PPO and candidate scorer, small sizes.
# TactileExploration-v0 trains in ~2 minutes on a loaded 2-core machine and then beats random
# touches on its training object (tests/test_learned_train.py checks it). The evaluation env
# needs --eval-env-kwargs (see ppo.yml).
#
#   python -m rl_zoo3.train --algo ppo --env TactileExploration-v0 --gym-packages tactile_envs \
#       --conf-file scripts/configs/ppo_smoke.yml --seed 0 --eval-freq 1024 --eval-episodes 2 \
#       --eval-env-kwargs object:"'rounded_box'" R:16 K:32 touch_budget:8 randomize_pose:True
#   python -m rl_zoo3.enjoy --algo ppo --env TactileExploration-v0 --gym-packages tactile_envs \
#       -f logs --no-render -n 40
TactileExploration-v0:
  n_timesteps: 2048
  policy: policies.extractors.CandidateActorCriticPolicy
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
  env_wrapper:
    - tactile_envs.wrappers.EndOnTouchError
    - tactile_envs.wrappers.ScaleReward: {scale: 100.0}
  learning_rate: 0.001
  n_steps: 128
  batch_size: 64
  n_epochs: 5
  gamma: 0.9
  gae_lambda: 0.9
  ent_coef: 0.0
  clip_range: 0.2

# one grasp per episode, ~0.5 s of physics each: 32 steps
TaskGrasp-v0:
  n_timesteps: 32
  policy: MultiInputPolicy
  policy_kwargs:
    net_arch: [32, 32]
  n_envs: 1
  env_kwargs:
    mugs: training
  learning_rate: 0.001
  n_steps: 16
  batch_size: 16
  n_epochs: 2
  gamma: 0.0
  ent_coef: 0.01
