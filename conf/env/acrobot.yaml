# Gymnasium Acrobot-v1, stepped in torch (rlpipe/torch_envs.py).
defaults:
  - env_schema
  - _self_

name: Acrobot-v1
backend: torch                # Gymnasium's dynamics batched in torch, bitwise equal (tests/test_torch_envs.py)
max_episode_steps: 500
num_envs: 4
truncation_is_terminal: false
normalize_observations: false # the angular velocities' bounds (4 pi, 9 pi) are far wider than they move
reward_shaping: null
plot_ylim: [-520, 0]
success: terminated      # evaluation success: the tip swung above the bar before the time limit
