# @package _global_
# Applied to `algo=sac env=walker2d`: RL Zoo's SAC on MuJoCo (hyperparams/sac.yml `mujoco-defaults`:
# SB3's SAC with learning_starts 10000), as benchmarks/sb3_mujoco.py runs SB3 on Walker2d-v5. One copy
# and one gradient step per frame, as SB3 steps it (`train_freq 1, gradient_steps 1`); the issue's
# budget of 300,000 frames.
trainer:
  iterations: 290000    # 10,000 random warm-up frames + 290,000 x 1 = 300,000 frames per member
  eval_every: 5000      # every 5,000 frames
  log_every: 1000
  compile_options:      # inductor's vector code off: 0.91x (TD3) and 0.92x (SAC) the update's time at HalfCheetah, K=3
    cpp:                # (benchmarks/update_cost.py, 2 repeats each: TD3 134/135 -> 120/126 ms, SAC 109/107 -> 104/96 ms)
      simdlen: 1

env:
  num_envs: 1

algo:
  init_random_frames: 10000
