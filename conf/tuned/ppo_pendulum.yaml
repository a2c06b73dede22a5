# @package _global_
# Applied to `algo=ppo env=pendulum`: RL Zoo's PPO Pendulum-v1 (hyperparams/ppo.yml: 4 envs x 1024
# steps, gamma 0.9, gae_lambda 0.95, 10 epochs, lr 1e-3, clip 0.2), without its gSDE exploration,
# which TorchRL does not have; so 200k frames instead of Zoo's 100k.
trainer:
  iterations: 49        # 49 x 4 x 1024 = 200.7k frames per member
  eval_every: 2
  log_every: 1
  checkpoint_every: 10

algo:
  num_steps: 1024
  gamma: 0.9
  actor:
    lr: 1.0e-3
  critic:
    lr: 1.0e-3
