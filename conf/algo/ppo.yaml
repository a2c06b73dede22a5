# PPO (rlpipe/algos/ppo.py): on-policy; each iteration collects env.num_envs x num_steps frames, then
# trains num_epochs passes of shuffled minibatches of batch_size frames (per member) over them.
# Every key's default, doc and range is rlpipe/schema.py's PPOConfig (its one home): SB3's PPO
# (stable-baselines3 ppo.py); conf/tuned/ppo_<env>.yaml set RL Zoo's.
defaults:
  - ppo_schema
  - _self_
