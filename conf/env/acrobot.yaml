# Gymnasium Acrobot-v1, stepped in torch (rlpipe/torch_envs.py).
# Observations stay raw (EnvConfig's default): the angular velocities' bounds (4 pi, 9 pi) are far
# wider than they move.
defaults:
  - env_schema
  - _self_

name: Acrobot-v1
backend: torch                # Gymnasium's dynamics batched in torch, bitwise equal (tests/test_torch_envs.py)
max_episode_steps: 500
plot_ylim: [-520, 0]
success: terminated      # evaluation success: the tip swung above the bar before the time limit
