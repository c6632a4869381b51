# rl-zoo3 hyperparameters for PPO on the tactile-envs environments (one entry per env id, the
# zoo's convention: one file per algorithm). These are the settings of the shipped checkpoints
# in assets/checkpoints (their manifests record the timesteps and the lineage).
#
#   python -m rl_zoo3.train --algo ppo --env TactileExploration-v0 --gym-packages tactile_envs \
#       --conf-file scripts/configs/ppo.yml --seed 0 --eval-freq 4096 --save-freq 4096 \
#       --eval-env-kwargs object:"['rounded_box', 'cylinder', 'torus', 'teapot']" R:24 K:64 \
#       touch_budget:20 randomize_pose:True
#   python -m rl_zoo3.train --algo ppo --env TaskGrasp-v0 --gym-packages tactile_envs \
#       --conf-file scripts/configs/ppo.yml --seed 0 --vec-env subproc --eval-freq 1000 \
#       --eval-episodes 12 --eval-env-kwargs mugs:"'novel'"
#   python -m rl_zoo3.enjoy --algo ppo --env TactileExploration-v0 --gym-packages tactile_envs \
#       -f logs --no-render -n 100
#
# rl-zoo3 2.9.2 builds its evaluation env from --eval-env-kwargs (else --env-kwargs), never from
# this file's env_kwargs: without either, the evaluation env has the env's default R and K and
# the first evaluation (--eval-freq, 25000 steps by default) fails on the observation shapes. Give
# --eval-env-kwargs as above, or --eval-freq -1. scripts/train.py passes the file's env_kwargs
# itself, runs the same training and writes the model with a manifest (SHA-256, command,
# versions, lineage of --init-from, learned-vs-random evaluation).

# PPO with the permutation-equivariant candidate scorer (policies.extractors), trained on
# built-in shapes; the duck and the real benchmark meshes (the Stanford bunny, Spot, ...) are held
# out for evaluation (scripts/evaluate.py). Four training objects: the env caches 4 MuJoCo scenes
# per process, and a fifth object would rebuild a scene (seconds) on many resets.
TactileExploration-v0:
  n_timesteps: 200000
  policy: policies.extractors.CandidateActorCriticPolicy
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
  # the reward is a small error decrease (~1e-3 per touch); an unexecutable touch ends the episode
  env_wrapper:
    - tactile_envs.wrappers.EndOnTouchError
    - tactile_envs.wrappers.ScaleReward: {scale: 100.0}
  learning_rate: lin_0.0005
  n_steps: 256
  batch_size: 128
  n_epochs: 5
  gamma: 0.95
  gae_lambda: 0.9
  ent_coef: 0.003
  clip_range: 0.2
  max_grad_norm: 0.5

# Choose one representative grasp of the SOM codebook for a mug and a task. The observation is
# small (task one-hot, mug dims, handle direction), so SB3's MultiInputPolicy MLP is enough.
# Trained on the training mugs; evaluate on the novel ones (--eval-env-kwargs mugs:"'novel'").
TaskGrasp-v0:
  n_timesteps: 8000
  policy: MultiInputPolicy
  policy_kwargs:
    net_arch: [64, 64]
  n_envs: 2
  # the shipped agent chose among the thesis codebook's 203 grasps (the 8 thesis training mugs);
  # the default codebook (mug families) has another size; it was trained with the floating wrist
  # (the env's executor then) at any yaw, the grasps executed as demonstrated
  env_kwargs:
    mugs: training
    codebook: thesis
    arm: floating
    adapt_grasps: false
  learning_rate: 0.001
  n_steps: 64
  batch_size: 64
  n_epochs: 10
  gamma: 0.0
  ent_coef: 0.01
