# @package _global_
# Applied to `algo=a2c env=lunarlander_continuous` (the defaults list's `optional tuned: ${algo}_${env}`)
# and so to `experiment=lunarlander_a2c`: still A2C (one gradient step per fresh batch), with what
# made it solve LunarLanderContinuous here (docs/algorithms/a2c.md "Learning: LunarLanderContinuous
# and CartPole"; the report's values in experiment/lunarlander_a2c_report.yaml):
env:
  num_envs: 16          # 16 segments x 8 steps = 128 frames per update
  # Returns of hundreds make the critic's targets and gradients huge; a constant scale keeps the
  # optimal policy and is a training-env-only transform like shaping (eval reports true returns).
  reward_shaping:
    _target_: torchrl.envs.RewardScaling
    loc: 0.0
    scale: 0.01

trainer:
  iterations: 39062     # 39062 x 128 = 5.0M frames
  log_every: 500

algo:
  num_steps: 8          # shorter segments: more, fresher updates per frame
  gae_lambda: 0.9       # GAE: less variance than the lambda=1 returns
  entropy_coef: 1.0e-3
  max_grad_norm: 0.5
  lr_end_factor: 0.0    # both learning rates decay linearly to 0 over the run
  actor:
    lr: 1.0e-3
  critic:
    lr: 1.0e-3
