# SAC (rlpipe/algos/sac.py): off-policy, continuous actions; each iteration collects frames_per_batch
# frames (a multiple of env.num_envs) and takes updates_per_batch gradient steps on replay draws.
# Every key's default, doc and range is rlpipe/schema.py's SACConfig (its one home): SB3's SAC
# (stable-baselines3 sac.py); conf/tuned/sac_<env>.yaml set RL Zoo's.
defaults:
  - sac_schema
  - _self_
