# DQN (rlpipe/algos/dqn.py): every key's default, doc and range is rlpipe/schema.py's DQNConfig (its one
# home). With env=mountaincar, conf/tuned/dqn_mountaincar.yaml pins the tutorial's training values
# instead (docs/algorithms/dqn.md "How the defaults differ from the tutorial").
defaults:
  - dqn_schema
  - _self_
