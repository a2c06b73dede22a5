# @package _global_
# Optuna search over the MountainCar DQN recipe (the tutorial's "Next steps"), with src/search.py:
#   python src/search.py experiment=mountaincar_dqn_optuna                 # 20 trials, 3 seeds each
#   python src/search.py experiment=mountaincar_dqn_optuna search.n_jobs=2 # 2 trial processes at a time
#   python src/search.py experiment=mountaincar_dqn_optuna search.resume=true   # after a crash
# Each trial trains num_seeds members in one process; its objective is their IQM final return.
defaults:
  - override /algo: dqn
  - override /env: mountaincar

num_seeds: 3

search:
  study_name: mountaincar_dqn
  objective: iqm          # of the members' final returns (mean | iqm)
  pruner:
    warmup_evaluations: 50  # DQN on MountainCar sits at -200 for its first 30-50k iterations
  space:                  # config keys, nested as in the config: {type: float|int, low, high, log} | {type: categorical, choices}
    algo:
      lr: {type: float, low: 1.0e-4, high: 2.0e-3, log: true}
      exploration:
        annealing_steps: {type: int, low: 5000, high: 50000}
      target_update:
        period: {type: categorical, choices: [250, 500, 1000, 2000]}
    env:
      reward_shaping:
        position_coef: {type: float, low: 0.0, high: 0.2}
        velocity_coef: {type: float, low: 0.0, high: 0.2}
