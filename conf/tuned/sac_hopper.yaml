# @package _global_
# Applied to `algo=sac env=hopper`: RL Zoo's SAC (hyperparams/sac.yml `mujoco-defaults`), from tuned/shared/mujoco_offpolicy.yaml.
defaults:
  - shared/mujoco_offpolicy
  - _self_
