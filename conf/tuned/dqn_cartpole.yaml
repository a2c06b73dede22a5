# @package _global_
# Applied to `algo=dqn env=cartpole`: RL Zoo's DQN CartPole-v1 (hyperparams/dqn.yml: 50k steps, lr
# 2.3e-3, batch 64, 1000 random steps, 128 gradient steps every 256 env steps, target update every 10
# env steps, epsilon 1 -> 0.04 over 16% of the run, 256-256 network; SB3's Huber loss, no double DQN,
# gradient norm 10). Here the 256 env steps are 64 steps of 4 copies, and the target period and the
# epsilon schedule count gradient steps. SB3 updates the target every 10 env steps while collecting,
# when the online network does not change: once per 128 gradient steps. 8000 - 1000 warm-up env
# steps of epsilon decay = 3500 gradient steps.
trainer:
  iterations: 191         # 1024 random frames + 191 x 256 = 49,920 frames per member
  eval_every: 10
  log_every: 10
  checkpoint_every: 50

algo:
  frames_per_batch: 256
  updates_per_batch: 128
  batch_size: 64
  buffer_size: 102400     # Zoo: 100k; never full in 50k frames, and a multiple of 256 (MemberSampler)
  init_random_frames: 1000
  lr: 2.3e-3
  lr_end_factor: 1.0
  loss_function: smooth_l1
  double_dqn: false
  max_grad_norm: 10.0
  target_update:
    period: 128
  exploration:
    eps_end: 0.04
    annealing_steps: 3500
  q_network:
    num_cells: [256, 256]
    init: torch_default
