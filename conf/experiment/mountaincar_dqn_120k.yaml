# @package _global_
# MountainCar-v0 DQN in 120,000 env steps (issue 14), across seeds:
#   python src/train.py experiment=mountaincar_dqn_120k num_seeds=5
# Starts from RL Zoo's tuned DQN (hyperparams/dqn.yml, MountainCar-v0: n_timesteps 1.2e5, lr 4e-3,
# batch 128, buffer 10000, learning_starts 1000, gamma 0.98, target_update_interval 600, train_freq 16
# with gradient_steps 8, exploration_fraction 0.2 to eps 0.07, net_arch [256, 256]; SB3's DQN: Huber
# loss, gradient norm 10), laid out as this trainer steps it: 4 env copies per iteration and 2
# gradient steps, so the same 0.5 updates per env step; with the tutorial's reward shaping
# (conf/env/mountaincar.yaml) on the training env, and 3-step returns (algo.n_steps), which took it
# from IQM -105.2 to -98.9 over seeds 0-4 (docs/algorithms/dqn.md "MountainCar in 120k env steps:
# `experiment=mountaincar_dqn_120k`").
defaults:
  - override /algo: dqn
  - override /env: mountaincar

env:
  normalize_observations: true   # Zoo's recipe reads observations in [-1, 1] (tuned/ feeds the tutorial's raw ones)
  truncation_is_terminal: false  # a time-limit end bootstraps (SB3 handles timeouts so)

trainer:
  iterations: 29750   # (120,000 - 1,000 warm-up frames) / 4 frames per iteration: 120,000 env steps in all
  eval_every: 500
  log_every: 250
  checkpoint_every: 5000

algo:                 # a constant lr and no double DQN (Zoo's) come from tuned/dqn_mountaincar.yaml
  updates_per_batch: 2
  batch_size: 128
  buffer_size: 10000
  init_random_frames: 1000
  lr: 4.0e-3
  gamma: 0.98           # Zoo's (tuned/'s 1.0 is the tutorial's)
  n_steps: 3
  loss_function: smooth_l1
  max_grad_norm: 10.0
  target_update:
    period: 300         # gradient steps: 150 iterations, Zoo's 600 env steps
  exploration:
    eps_end: 0.07
    annealing_steps: 12000  # gradient steps: 6000 iterations, 24,000 env steps (Zoo's 0.2 of 120k)
    base_epsilon: 0.0       # Zoo's epsilon ends at eps_end (tuned/'s 0.1 floor is the tutorial's)
  q_network:
    num_cells: [256, 256]
    init: torch_default
