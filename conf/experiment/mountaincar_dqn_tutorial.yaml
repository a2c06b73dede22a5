# @package _global_
# The TF-Agents MountainCar DQN tutorial (shared/seeds/dqn_mountaincar_tf_agents_tutorial.txt) as its
# code ran with tf-agents 0.19, including the library defaults it left in force. Most of its values
# are already what `algo=dqn env=mountaincar` composes to, so they are not repeated here:
# - tuned/dqn_mountaincar.yaml: gamma 1.0 (DqnAgent is built without `gamma`: TF-Agents' default),
#   no double DQN, a constant Adam learning rate (lr_end_factor 1.0), raw (position, velocity)
#   observations (normalize_observations false), truncation_is_terminal true (suite_gym.wrap_env
#   turns gym's 200-step TimeLimit `done` into a termination), and base_epsilon 0.1 (the
#   decaying-epsilon wrapper falls back to agent.collect_policy, itself epsilon-greedy with
#   DqnAgent's default epsilon_greedy=0.1);
# - DQNConfig and TrainerConfig (rlpipe/schema.py): frames_per_batch 4 (collect_steps_per_iteration),
#   one update per iteration, max_grad_norm null (DqnAgent's gradient_clipping default: None),
#   iterations 150000 (num_iterations), eval_every 1000 (eval_interval), log_every 200 (log_interval),
#   and checkpoint_every 10000 (not in the tutorial: the trainer's default).
# tests/test_config.py test_tutorial_experiment_is_the_tutorial_as_it_ran holds every one of them.
defaults:
  - override /algo: dqn
  - override /env: mountaincar

env:
  num_envs: 1                  # one shaped env stepped 4 times per iteration
  # Replay pairs that cross an episode boundary are masked in TF-Agents; TorchRL stores (s, a, r, s')
  # transitions, so no such pair exists to train on.

trainer:
  final_policy: last  # the tutorial reports the return of its last weights
