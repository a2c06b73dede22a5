# @package _global_
# Applied to `algo=a2c env=cartpole`: the report's phase 1 (categorical actor), with learning rates
# that learn CartPole in a few hundred updates (the report's 5e-5 actor lr is tuned for LunarLander).
trainer:
  iterations: 1000      # 1000 x 4 copies x 32 steps = 128k frames
  eval_every: 50
  log_every: 50

algo:
  actor:
    lr: 1.0e-3
  critic:
    lr: 5.0e-3
