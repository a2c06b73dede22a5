# Gymnasium Ant-v5 (MuJoCo): 8 joint torques in [-1, 1], 105 observations (v5 includes the contact
# forces, which v4 left out by default: published v4 numbers are not comparable); a healthy bonus of 1
# per step plus the forward velocity minus control and contact costs. It terminates when the torso
# leaves its healthy height, and truncates at 1000 steps.
defaults:
  - env_schema
  - _self_

name: Ant-v5
max_episode_steps: 1000
plot_ylim: [-1000, 7000]
