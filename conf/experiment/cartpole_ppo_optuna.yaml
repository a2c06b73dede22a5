# @package _global_
# A small Optuna search over PPO on CartPole (src/search.py), cheap enough to compare pruning
# against none (docs/benchmarks.md "Searches: does pruning save work?"):
#   python src/search.py experiment=cartpole_ppo_optuna                          # median pruner
#   python src/search.py experiment=cartpole_ppo_optuna search.pruner.type=none search.study_name=cartpole_ppo_unpruned
defaults:
  - override /algo: ppo
  - override /env: cartpole

num_seeds: 2
trainer:
  iterations: 120        # 120 x 8 copies x 32 steps = 30.7k frames per member: where recipes differ
  eval_every: 10         # the pruner's evaluations: 12 a trial
  checkpoint_every: 40   # a pruned or crashed trial loses at most 40 iterations
  compile: false         # a trial is short: compiling the update (~20 s) would cost more than it saves

search:
  study_name: cartpole_ppo
  n_trials: 12
  pruner:
    warmup_evaluations: 3
  space:
    algo:
      actor:
        lr: {type: float, low: 1.0e-5, high: 3.0e-3, log: true}
      critic:
        lr: {type: float, low: 1.0e-5, high: 3.0e-3, log: true}
      clip_epsilon: {type: float, low: 0.05, high: 0.4}
      gae_lambda: {type: float, low: 0.8, high: 1.0}
      num_epochs: {type: int, low: 1, high: 20}
