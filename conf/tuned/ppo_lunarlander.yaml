# @package _global_
# Applied to `algo=ppo env=lunarlander`: RL Zoo's PPO LunarLander (hyperparams/ppo.yml, LunarLander-v2:
# 16 envs x 1024 steps, minibatch 64, 4 epochs, gamma 0.999, gae_lambda 0.98, entropy 0.01, SB3's
# lr 3e-4), 1M frames, with SB3's orthogonal init.
env:
  num_envs: 16

trainer:
  iterations: 61        # 61 x 16 x 1024 = 999.4k frames per member
  eval_every: 3
  log_every: 1
  checkpoint_every: 10

algo:
  num_steps: 1024
  num_epochs: 4
  gamma: 0.999
  gae_lambda: 0.98
  entropy_coef: 0.01
  init: orthogonal      # SB3's init: IQM 249.1 against 143.2 with torch's default, where one member never landed
                        # (docs/algorithms/ppo.md "Learning")
