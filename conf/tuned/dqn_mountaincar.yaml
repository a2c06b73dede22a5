# @package _global_
# Applied to `algo=dqn env=mountaincar` (the defaults list's `optional tuned: ${algo}_${env}`).
# The tutorial's training values (experiment/mountaincar_dqn_tutorial.yaml explains each), which
# learned better here than every variant of them tried (docs/algorithms/dqn.md "How the defaults
# differ from the tutorial"). Two differences: each iteration's 4 frames are one step of 4 env copies
# (env.num_envs: 4, rlpipe/schema.py EnvConfig's default) instead of 4 steps of one env, the same
# frames and updates per iteration in a quarter of the TorchRL calls (1.4-1.8x the updates/s here,
# and 6 of 6 seeds at -110 or better against the one-env layout's 3 of 4); and `trainer.final_policy`
# (TrainerConfig's default: validated) picks the agent after training.
algo:
  gamma: 1.0
  double_dqn: false
  lr_end_factor: 1.0
  exploration:
    base_epsilon: 0.1
env:
  truncation_is_terminal: true
  normalize_observations: false  # the tutorial feeds raw observations (env/mountaincar.yaml maps them onto [-1, 1])
