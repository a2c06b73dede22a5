# A2C (rlpipe/algos/a2c.py): on-policy, one update per collected batch of env.num_envs x num_steps frames.
# Every key's default, doc and range is rlpipe/schema.py's A2CConfig (its one home).
defaults:
  - a2c_schema
  - _self_
