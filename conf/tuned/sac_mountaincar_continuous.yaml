# @package _global_
# Applied to `algo=sac env=mountaincar_continuous`: RL Zoo's tuned SAC MountainCarContinuous-v0
# (hyperparams/sac.yml: 50k steps, lr 3e-4, buffer 50k, batch 512, ent_coef 0.1, train_freq 32 with
# gradient_steps 32, gamma 0.9999, tau 0.01, net_arch [64, 64]) without its gSDE, not wired here:
# Ornstein-Uhlenbeck noise on the collected actions instead, as Zoo's TD3 recipe for this env
# (hyperparams/td3.yml: noise_type ornstein-uhlenbeck, noise_std 0.5) but 30x faster (dt 0.3), which
# reaches the flag in 91.5% of noise-only episodes against 7.2% (benchmarks/ou_noise_reach.py).
# Zoo's 50k frames: 3 members at 97.5-97.7 (last weights too); run on to 100k, two members' last
# weights fell to standing still (docs/algorithms/sac.md "MountainCarContinuous: exploration by
# correlated noise (`algo.ou_noise`)").
trainer:
  iterations: 1547      # 512 random warm-up frames + 1547 x 32 = 50,016 frames per member
  eval_every: 100
  log_every: 25
  checkpoint_every: 500

algo:
  frames_per_batch: 32  # 8 steps of the 4 copies, then 32 gradient steps: Zoo's train_freq 32
  updates_per_batch: 32
  batch_size: 512
  buffer_size: 50016   # Zoo 50k, rounded up to a multiple of the 32 frames per batch (with num_seeds > 1)
  init_random_frames: 512
  gamma: 0.9999
  tau: 0.01
  learn_alpha: false
  alpha_init: 0.1
  actor:
    num_cells: [64, 64]
  critic:
    num_cells: [64, 64]
  ou_noise:
    enabled: true
    dt: 0.3             # not SB3's 0.01: see above
