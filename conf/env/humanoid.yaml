# Gymnasium Humanoid-v5 (MuJoCo): 17 joint torques in [-0.4, 0.4], 348 observations; a healthy bonus
# of 5 per step plus 1.25 x the forward velocity minus control and contact costs. It terminates when
# the torso's height leaves [1, 2], and truncates at 1000 steps. (MuJoCo 4 prints a deprecation
# warning about the model's `settotalmass` when it loads: harmless.)
defaults:
  - env_schema
  - _self_

name: Humanoid-v5
max_episode_steps: 1000
plot_ylim: [0, 7000]
