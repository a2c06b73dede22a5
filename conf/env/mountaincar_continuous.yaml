# Gymnasium MountainCarContinuous-v0: force in [-1, 1], reward 100 at the flag minus 0.1 * force^2 per
# step. Through Gymnasium (no torch port yet); exploration, not the physics, is the hard part.
defaults:
  - env_schema
  - _self_

name: MountainCarContinuous-v0
max_episode_steps: 999
normalize_observations: true  # observation bounds mapped onto [-1, 1], as for MountainCar-v0
plot_ylim: [-60, 110]
success: terminated      # evaluation success: the car reached the flag before the time limit
