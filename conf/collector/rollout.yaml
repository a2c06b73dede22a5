# A plain loop over one step function (rlpipe/rollout.py): the policy, the env's dynamics, the time
# limit and the auto-reset of a torch-native env (env.backend=torch), compiled together with
# `compile: true`. On-policy algorithms (a2c, ppo) on envs without transforms; ~10 ms of TorchRL's
# per-step cost saved at 16 members (docs/benchmarks.md). compile: false is the sync collector's
# path exactly.
_target_: rlpipe.rollout.Rollout
compile: true
