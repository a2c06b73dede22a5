# Gymnasium BipedalWalker-v3 (Box2D): 4 joint torques in [-1, 1], 24 observations (lidar included);
# -100 for falling, about 300 for walking to the end. The harder continuous case.
# Observations stay raw (EnvConfig's default): the lidar's and velocities' bounds are not informative
# (+-inf for some).
defaults:
  - env_schema
  - _self_

name: BipedalWalker-v3
max_episode_steps: 1600
plot_ylim: [-150, 330]
success: 300             # evaluation success: an episode return of 300 or more (the "solved" level)
