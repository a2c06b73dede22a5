# Gymnasium Hopper-v5 (MuJoCo): 3 joint torques in [-1, 1], 11 observations; the reward is a healthy
# bonus of 1 per step, plus the forward velocity, minus 1e-3 x the squared torques. An episode
# terminates when the hopper falls (unhealthy height or angle): no bootstrap there; the time limit
# truncates at 1000 steps.
defaults:
  - env_schema
  - _self_

name: Hopper-v5
max_episode_steps: 1000
plot_ylim: [0, 4000]
