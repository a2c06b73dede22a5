# @package _global_
# Applied to `algo=td3 env=hopper`: RL Zoo's TD3 (hyperparams/td3.yml `mujoco-defaults`: Gaussian action noise of std 0.1, TD3Config's exploration_noise), from tuned/shared/mujoco_offpolicy.yaml.
defaults:
  - shared/mujoco_offpolicy
  - _self_
