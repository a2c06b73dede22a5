# Gymnasium Pendulum-v1 (continuous torque in [-2, 2]), stepped in torch (rlpipe/torch_envs.py).
defaults:
  - env_schema
  - _self_

name: Pendulum-v1
backend: torch                # Gymnasium's dynamics batched in torch, bitwise equal (tests/test_torch_envs.py)
max_episode_steps: 200
plot_ylim: [-1700, 0]
success: -200            # evaluation success: an episode return of -200 or more (swung up and held)
