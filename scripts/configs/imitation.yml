# Imitation of the look-ahead oracle (scripts/imitate.py, policies.imitation), then PPO.
#
# Stage 1 (this file): behaviour cloning on the oracle's own episodes, then DAgger rounds (the
# learner acts with probability 1 - beta, the oracle labels every visited state). The network and
# its PPO hyperparameters come from `ppo_conf` (an rl-zoo3 file), so that stage 2, PPO
# fine-tuning, continues the same model:
#
#   python scripts/imitate.py --out outputs/imitation --finetune-steps 50000
#
# runs both stages (stage 2 is scripts/train.py --init-from OUT/exploration_dagger.zip with
# `ppo_conf` and this file's env_kwargs).
TactileExploration-v0:
  ppo_conf: ppo.yml
  # the training distribution: the object suite's train split, random placements
  env_kwargs:
    object: suite:train
    R: 24
    K: 64
    touch_budget: 20
    randomize_pose: true
  # the fast look-ahead: every candidate screened by batched fantasy posteriors, the best few
  # (at most 4, within 20% of the best screen score) checked exactly. Every candidate, not every
  # second one (max_evaluations: 32 of K = 64 labels only even indices, a restriction the
  # permutation-equivariant scorer cannot represent: measured, the thinned oracle's choice was
  # the full one's on 40% of 200 states)
  oracle: {metric: chamfer_norm, max_evaluations: null, shortlist: 4, shortlist_margin: 0.2}
  dagger:
    rounds: 3
    states_per_round: 600
    validation_states: 200
    beta_decay: 0.5
    epochs: 60
    batch_size: 64
    learning_rate: 0.003

# Cost-sensitive imitation (stage 1 of the shipped assets/checkpoints/exploration_agent.zip):
# every visited state is labelled with the exact one-step gain of *every* valid candidate (K = 64
# look-aheads, about 0.3 s per state on one core), and the scorer regresses each candidate's
# captured share of the best gain (policies.imitation, loss "gains"). Round 0 walks the thesis
# sampler with the oracle's touch mixed in (first_beta), round 1 the round-0 learner (beta 0.5).
# Two worker processes label chunks of 500 states; 35-50 minutes on 2 cores. Stage 2 is 16384
# PPO steps from the imitation model (ppo.yml on these env_kwargs, about 15 minutes):
#
#   python scripts/imitate.py --recipe cost_sensitive --out outputs/imitation_cs --name exploration_agent \
#       --finetune-steps 16384
cost_sensitive:
  ppo_conf: ppo.yml
  env_kwargs:
    object: suite:train
    R: 24
    K: 64
    touch_budget: 40
    randomize_pose: true
    metric_points: 1000  # cheaper look-ahead metrics (within 2% of the full Chamfer distance)
  oracle: {metric: chamfer_norm, max_evaluations: null}
  dagger:
    rounds: 2
    states_per_round: [6000, 3000]
    validation_states: 500
    first_walker: multi_fidelity
    first_beta: 0.3
    beta_decay: 0.5
    loss: gains
    temperature: 1.0
    epochs: 40
    batch_size: 64
    learning_rate: 0.001
    workers: 2
    chunk_states: 500

# A 2-minute run of the same recipe (tests, and to try the command).
smoke:
  env_id: TactileExploration-v0
  ppo_conf: ppo_smoke.yml
  env_kwargs:
    object: [rounded_box, cylinder]
    R: 16
    K: 16
    touch_budget: 8
    randomize_pose: true
  oracle: {metric: chamfer_norm, max_evaluations: null}
  dagger:
    rounds: 2
    states_per_round: 48
    validation_states: 16
    beta_decay: 0.5
    epochs: 10
    batch_size: 32
    learning_rate: 0.003
