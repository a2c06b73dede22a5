# @package _global_
# Applied to `algo=dqn env=acrobot`: RL Zoo's DQN Acrobot-v1 (hyperparams/dqn.yml: 100k steps, lr
# 6.3e-4, batch 128, buffer 50k, one gradient step per env step, target update every 250 env steps,
# epsilon 1 -> 0.1 over 12% of the run, 256-256 network; SB3's Huber loss, no double DQN, gradient
# norm 10). Zoo starts learning at once; here one batch of random frames fills the buffer first.
trainer:
  iterations: 24968       # 128 random frames + 24968 x 4 = 100k frames per member
  log_every: 500
  checkpoint_every: 5000

algo:
  updates_per_batch: 4
  batch_size: 128
  buffer_size: 50000
  init_random_frames: 128
  lr: 6.3e-4
  lr_end_factor: 1.0
  loss_function: smooth_l1
  double_dqn: false
  max_grad_norm: 10.0
  target_update:
    period: 250
  exploration:
    eps_end: 0.1
    annealing_steps: 12000
  q_network:
    num_cells: [256, 256]
    init: torch_default
