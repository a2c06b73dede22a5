# @package _global_
# The base of the MuJoCo SAC/TD3 tuned files (tuned/{sac,td3}_<task>.yaml name it first): RL Zoo's
# `mujoco-defaults` (hyperparams/sac.yml, td3.yml: SB3's defaults with learning_starts 10000), as
# benchmarks/sb3_mujoco.py runs SB3. One copy and one gradient step per frame, as SB3 steps it
# (`train_freq 1, gradient_steps 1`), for 300,000 frames.
trainer:
  iterations: 290000    # 10,000 random warm-up frames + 290,000 x 1 = 300,000 frames per member
  eval_every: 5000      # every 5,000 frames
  log_every: 1000
  compile_backend: aot_eager  # faster than inductor for these wide MLPs (docs/algorithms/td3.md, update cost)

env:
  num_envs: 1

algo:
  init_random_frames: 10000
