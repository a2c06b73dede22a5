# @package _global_
# Optuna search around the 120k-step MountainCar recipe (experiment=mountaincar_dqn_120k), with
# src/search.py; 20 trials of 3 members each, two trial processes at a time (~1.5 h on 2 cores):
#   python src/search.py experiment=mountaincar_dqn_120k_optuna
# Each trial's objective is its members' IQM final return (validated policy, 100 test episodes).
# The space spans what the hand-tuned recipe fixed by hand: step size and its decay (the recipe's
# last weights are poor at a constant 4e-3), n-step, target period, exploration and discount.
defaults:
  - /experiment/mountaincar_dqn_120k

num_seeds: 3

search:
  study_name: mountaincar_dqn_120k
  n_jobs: 2
  objective: iqm
  pruner:
    warmup_evaluations: 30  # of 59: half the run; a MountainCar agent's early evaluations say little
    startup_trials: 4
  space:
    algo:
      lr: {type: float, low: 1.0e-3, high: 1.0e-2, log: true}
      lr_end_factor: {type: float, low: 0.05, high: 1.0}
      gamma: {type: categorical, choices: [0.98, 0.99]}
      n_steps: {type: categorical, choices: [1, 3, 5]}
      target_update:
        period: {type: categorical, choices: [150, 300, 600, 1200]}
      exploration:
        annealing_steps: {type: int, low: 4000, high: 24000}
        eps_end: {type: float, low: 0.01, high: 0.1}
