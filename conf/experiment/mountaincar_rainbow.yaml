# @package _global_
# Rainbow (Hessel et al. 2018) on MountainCar-v0 in 120,000 env steps: experiment=mountaincar_dqn_120k
# with every DQN-family option on at once (issue 14):
#   python src/train.py experiment=mountaincar_rainbow num_seeds=3
# double DQN, dueling heads, 3-step returns (already in the 120k recipe), C51 over [-50, 0] (gamma
# 0.98 bounds the shaped returns by 1 / (1 - 0.98) = 50 steps' cost), proportional prioritized
# replay (Rainbow's alpha 0.5, beta 0.4 -> 1) and noisy layers (sigma_0 0.5) in place of epsilon-greedy.
# (51 atoms, beta 0.4 and sigma_0 0.5 are DQNConfig's defaults: rlpipe/schema.py.)
defaults:
  - mountaincar_dqn_120k
  - _self_

algo:
  double_dqn: true
  q_network:
    dueling: true
    noisy: true
  distributional:
    enabled: true
    v_min: -50.0
    v_max: 0.0
  prioritized_replay:
    enabled: true
    alpha: 0.5
  exploration:          # the noise explores: no epsilon-greedy
    eps_init: 0.0
    eps_end: 0.0
