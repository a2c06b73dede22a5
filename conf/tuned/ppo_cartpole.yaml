# @package _global_
# Applied to `algo=ppo env=cartpole`: RL Zoo's PPO CartPole-v1 (hyperparams/ppo.yml: 8 envs x 32 steps,
# minibatch 256, 20 epochs, gamma 0.98, gae_lambda 0.8, lr and clip range annealed linearly to 0).
env:
  num_envs: 8

trainer:
  iterations: 390       # 390 x 8 x 32 = 99.8k frames per member
  eval_every: 30        # 13 evaluations (every 7.7k frames): at every 10, evaluating took ~30% of the run
  log_every: 10
  checkpoint_every: 100

algo:
  num_steps: 32
  batch_size: 256
  num_epochs: 20
  gamma: 0.98
  gae_lambda: 0.8
  lr_end_factor: 0.0
  clip_end_factor: 0.0
  actor:
    lr: 1.0e-3
  critic:
    lr: 1.0e-3
