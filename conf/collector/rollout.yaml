# A plain loop over one step function (rlpipe/rollout.py): the policy, the env's dynamics, the time
# limit and the auto-reset of a torch-native env (env.backend=torch), compiled together with
# `compile: true`. On-policy algorithms (a2c, ppo) on envs without transforms. Measured at 16
# members (PPO CartPole, PureJaxRL's config, one core): the batch 727 -> 198 ms, the iteration
# 1,341 -> 669 ms (docs/benchmarks.md). compile: false is the sync collector's path exactly.
_target_: rlpipe.rollout.Rollout
compile: true
