# @package _global_
# Applied to `algo=dqn env=mountaincar` (the defaults list's `optional tuned: ${algo}_${env}`).
# Measured here (README, benchmarks): the tutorial's undiscounted, time-limit-terminal targets learn a
# better MountainCar policy than gamma=0.99 with bootstrapped truncation (seed 0: -143 vs about -100).
algo:
  gamma: 1.0                  # Q ~ -(shaped steps to the flag or to step 200): large action gaps
env:
  truncation_is_terminal: true  # keeps gamma=1 values bounded by the 200-step horizon
