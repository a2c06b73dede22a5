# @package _global_
# Applied to `algo=dqn env=mountaincar` (the defaults list's `optional tuned: ${algo}_${env}`).
# The tutorial's training recipe (experiment/mountaincar_dqn_tutorial.yaml, where each value is
# explained) learned better here than every variant tried (README "Why the defaults are the tutorial's
# training"), so these defaults train exactly as the tutorial; they differ in `trainer.final_policy`
# (config.yaml: best_eval), which picks the agent after training and does not change training.
algo:
  gamma: 1.0
  double_dqn: false
  lr_end_factor: 1.0
  exploration:
    base_epsilon: 0.1
env:
  num_envs: 1
  truncation_is_terminal: true
  normalize_observations: false
