# Gymnasium LunarLander-v3 with continuous=True (two engine throttles in [-1, 1]; the env clips).
# Built without a render mode: rgb_array rendering slows stepping ~4x even when no frame is taken.
defaults:
  - env_schema
  - _self_

name: LunarLander-v3
kwargs:
  continuous: true
max_episode_steps: 1000
plot_ylim: [-400, 320]
success: 200             # evaluation success: an episode return of 200 or more (the "solved" level)
