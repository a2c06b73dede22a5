# @package _global_
# Optuna search over the MountainCar DQN recipe (the tutorial's "Next steps"): run with -m.
#   python src/train.py -m experiment=mountaincar_dqn_optuna            # 20 trials, one at a time
# The objective is the run's final eval return (src/train.py returns it); Optuna maximises it.
# hydra-optuna-sweeper 1.3 pins optuna<3: in-memory studies only (a sqlite storage fails with
# SQLAlchemy 2, shared/FACTS.md), so trials run sequentially in this process's sweep.
defaults:
  - override /algo: dqn
  - override /env: mountaincar
  - override /hydra/sweeper: optuna

hydra:
  sweeper:
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: 0
    direction: maximize
    study_name: mountaincar_dqn
    n_trials: 20
    n_jobs: 1
    params:
      algo.lr: tag(log, interval(1.0e-4, 2.0e-3))
      algo.exploration.annealing_steps: int(interval(5000, 50000))
      algo.target_update.period: choice(250, 500, 1000, 2000)
      env.reward_shaping.position_coef: interval(0.0, 0.2)
      env.reward_shaping.velocity_coef: interval(0.0, 0.2)
