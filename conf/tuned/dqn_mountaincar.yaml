# @package _global_
# Applied to `algo=dqn env=mountaincar` (the defaults list's `optional tuned: ${algo}_${env}`).
# The tutorial's maths (experiment/mountaincar_dqn_tutorial.yaml, where each value is explained) with
# its 150,000 x (4 frames + 1 gradient step) laid out as 37,500 iterations of 16 env copies x 1 step
# + 4 gradient steps: the same frames per update and the same budget, in a quarter of the TorchRL
# calls (README "The defaults"; benchmarks/throughput.py).
algo:
  gamma: 1.0
  double_dqn: false
  lr_end_factor: 1.0
  exploration:
    base_epsilon: 0.1
  frames_per_batch: 16
  updates_per_batch: 4
env:
  num_envs: 16
  truncation_is_terminal: true
  normalize_observations: false
trainer:               # in iterations of 4 updates: the tutorial's 1000 / 200 / 10,000 steps
  iterations: 37500
  eval_every: 250
  log_every: 50
  checkpoint_every: 2500
