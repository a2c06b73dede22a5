# Gymnasium Walker2d-v5 (MuJoCo): 6 joint torques in [-1, 1], 17 observations; a healthy bonus of 1
# per step plus the forward velocity minus 1e-3 x the squared torques. It terminates when the
# walker falls, and truncates at 1000 steps.
defaults:
  - env_schema
  - _self_

name: Walker2d-v5
max_episode_steps: 1000
plot_ylim: [0, 6000]
