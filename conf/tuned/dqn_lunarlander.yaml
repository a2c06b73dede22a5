# @package _global_
# Applied to `algo=dqn env=lunarlander`. From RL Zoo's DQN LunarLander-v2 (hyperparams/dqn.yml: 100k
# steps, lr 6.3e-4, batch 128, buffer 50k, one gradient step per env step, target update every 250
# env steps, epsilon 1 -> 0.1 over 12% of the run, 256-256 network; SB3's Huber loss and gradient norm
# 10), which Zoo reports at 154 +- 79 after 100k steps, not solved. Changed for issue 14's target
# (IQM >= 230 within 500k): 500k frames with one gradient step per 2 env steps (half Zoo's rate: 250k
# steps in all, 2.5x Zoo's), epsilon annealed over the same 12% of the frames to 0.05, double DQN and
# 3-step returns (algo.n_steps).
trainer:
  iterations: 124750      # 1000 random frames + 124,750 x 4 = 500k frames per member
  eval_every: 2500        # every 10k frames
  log_every: 500

algo:
  updates_per_batch: 2
  batch_size: 128
  buffer_size: 50000
  init_random_frames: 1000
  lr: 6.3e-4
  lr_end_factor: 1.0
  n_steps: 3
  loss_function: smooth_l1
  max_grad_norm: 10.0
  target_update:
    period: 250
  exploration:
    eps_end: 0.05
    annealing_steps: 30000  # gradient steps: 60k frames
  q_network:
    num_cells: [256, 256]
    init: torch_default
