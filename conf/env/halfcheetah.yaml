# Gymnasium HalfCheetah-v5 (MuJoCo): 6 joint torques in [-1, 1], 17 observations; the reward is the
# forward velocity minus 0.1 x the squared torques. It never terminates: every episode is truncated at
# 1000 steps, so every end bootstraps.
defaults:
  - env_schema
  - _self_

name: HalfCheetah-v5
max_episode_steps: 1000
plot_ylim: [-1000, 12000]
