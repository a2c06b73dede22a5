# Gymnasium LunarLander-v3, discrete (noop, left, main, right engine). No torch port: Box2D physics.
defaults:
  - env_schema
  - _self_

name: LunarLander-v3
max_episode_steps: 1000
plot_ylim: [-400, 320]
success: 200             # evaluation success: an episode return of 200 or more (the "solved" level)
