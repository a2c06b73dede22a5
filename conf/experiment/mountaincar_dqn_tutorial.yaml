# @package _global_
# The TF-Agents MountainCar DQN tutorial (shared/seeds/dqn_mountaincar_tf_agents_tutorial.txt) as its
# code ran with tf-agents 0.19, including the library defaults it left in force.
defaults:
  - override /algo: dqn
  - override /env: mountaincar

env:
  num_envs: 1                  # one shaped env stepped 4 times per iteration
  normalize_observations: false # the tutorial feeds raw (position, velocity)
  truncation_is_terminal: true # suite_gym.wrap_env turns gym's 200-step TimeLimit `done` into a termination
  # Replay pairs that cross an episode boundary are masked in TF-Agents; TorchRL stores (s, a, r, s')
  # transitions, so no such pair exists to train on.

trainer:
  final_policy: last  # the tutorial reports the return of its last weights
  iterations: 150000  # num_iterations
  eval_every: 1000    # eval_interval
  log_every: 200      # log_interval
  checkpoint_every: 10000  # not in the tutorial: the trainer's default

algo:
  frames_per_batch: 4  # collect_steps_per_iteration
  updates_per_batch: 1
  gamma: 1.0          # DqnAgent is built without `gamma`: TF-Agents' default is 1.0
  double_dqn: false
  lr_end_factor: 1.0  # constant Adam learning rate
  max_grad_norm: null # DqnAgent's gradient_clipping default: None
  exploration:
    # The decaying-epsilon wrapper falls back to agent.collect_policy, which is itself
    # epsilon-greedy with DqnAgent's default epsilon_greedy=0.1.
    base_epsilon: 0.1
