# @package _global_
# Applied to `algo=sac env=ant`: RL Zoo's SAC on MuJoCo (hyperparams/sac.yml `mujoco-defaults`:
# SB3's SAC with learning_starts 10000), as benchmarks/sb3_mujoco.py runs SB3 on Ant-v5. One copy
# and one gradient step per frame, as SB3 steps it (`train_freq 1, gradient_steps 1`); the issue's
# budget of 200,000 frames.
trainer:
  iterations: 190000    # 10,000 random warm-up frames + 190,000 x 1 = 200,000 frames per member
  eval_every: 5000      # every 5,000 frames
  log_every: 1000
  compile_options:      # inductor's vector code off: 0.91x (TD3) and 0.92x (SAC) the update's time at HalfCheetah, K=3
    cpp:                # (benchmarks/update_cost.py, 2 repeats each: TD3 134/135 -> 120/126 ms, SAC 109/107 -> 104/96 ms)
      simdlen: 1

env:
  num_envs: 1

algo:
  init_random_frames: 10000
  buffer_size: 200000    # every frame of the 200k run (1M x 3 members of Humanoid's 348-dim observations would take ~8 GB)
