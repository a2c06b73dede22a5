# TD3 (rlpipe/algos/td3.py): off-policy, continuous actions; a deterministic actor with Gaussian
# exploration, clipped double Q, target-policy smoothing and delayed actor and target updates.
# Every key's default, doc and range is rlpipe/schema.py's TD3Config (its one home): SB3's TD3
# (stable-baselines3 td3.py), with RL Zoo's exploration noise (0.1 of each action's half range).
# DDPG is this with algo.policy_delay=1 algo.target_policy_noise=0 algo.num_qvalue_nets=1.
defaults:
  - td3_schema
  - _self_
