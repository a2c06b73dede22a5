# @package _global_
# Applied to `algo=sac env=humanoid`: RL Zoo's SAC (hyperparams/sac.yml `mujoco-defaults`), from
# tuned/shared/mujoco_offpolicy.yaml, for 200,000 frames.
defaults:
  - shared/mujoco_offpolicy
  - _self_

trainer:
  iterations: 190000    # 10,000 random warm-up frames + 190,000 x 1 = 200,000 frames per member
algo:
  buffer_size: 200000    # every frame of the 200k run (1M x 3 members of Humanoid's 348-dim observations would take ~8 GB)
