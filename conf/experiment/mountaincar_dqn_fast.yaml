# @package _global_
# `algo=dqn env=mountaincar` (the tutorial's maths and budget: 150,000 gradient steps, 4 frames each)
# laid out as 37,500 iterations of 16 env copies x 1 step + 4 gradient steps: a quarter of the TorchRL
# calls, about 3x the updates/s here (README "A faster layout"), but it learned worse than the 1 x 4 layout
# in the seeds measured, so it is not the default. For quick sweeps and smoke tests of changes.
defaults:
  - override /algo: dqn
  - override /env: mountaincar

env:
  num_envs: 16
algo:
  frames_per_batch: 16
  updates_per_batch: 4
trainer:               # in iterations of 4 updates: the defaults' 1000 / 200 / 10,000 steps
  iterations: 37500
  eval_every: 250
  log_every: 50
  checkpoint_every: 2500
