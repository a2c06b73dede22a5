# @package _global_
# Applied to `algo=sac env=lunarlander_continuous`: RL Zoo's SAC LunarLanderContinuous-v2
# (hyperparams/sac.yml: lr lin_7.3e-4, buffer 1M, batch 256, ent_coef auto, gamma 0.99, tau 0.01,
# train_freq 1, gradient_steps 1, learning_starts 10000, net_arch [400, 300], 500k steps) cut to fit
# this machine: 64-64 networks and the issue's 300k frames. With 3 members an update took ~0.2 s at
# [400, 300] (17 hours for 300k frames). The same updates per frame as Zoo's: 4 copies take 2 steps,
# then 8 gradient steps. Measured (seeds 0-2, 100 episodes, validated): 275.5, 262.9, 230.5, IQM 256.3
# in 69.6 min; at 200k frames seed 2 hovered (263.0, 260.8, -1.6; docs/algorithms/sac.md
# "LunarLanderContinuous and BipedalWalker: what fits this machine").
trainer:
  iterations: 36250     # 10,000 random warm-up frames + 36,250 x 8 = 300,000 frames per member
  eval_every: 625       # every 5,000 frames
  log_every: 125
  checkpoint_every: 1250
  compile_options:      # inductor's vector code off: SAC's step ~40% cheaper on this AVX2 CPU (docs/benchmarks.md "Update cost")
    cpp:
      simdlen: 1

algo:
  frames_per_batch: 8
  updates_per_batch: 8
  buffer_size: 200000   # the last 200k frames of the 300k (the measured run; Zoo's 1M holds all of its 500k)
  init_random_frames: 10000
  tau: 0.01
  lr_end_factor: 0.0    # Zoo's lin_: linear to 0 over the run, for the actor, critics and temperature
  alpha_lr: 7.3e-4
  actor:
    num_cells: [64, 64]
    lr: 7.3e-4
  critic:
    num_cells: [64, 64]
    lr: 7.3e-4
