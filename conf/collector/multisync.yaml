# TorchRL's MultiSyncCollector: `num_workers` processes, each stepping its own env.num_envs copies
# with the same weights (pushed to every worker before each batch); one batch stacks all workers'
# segments, so an update sees num_workers x env.num_envs x num_steps frames.
# On this 2-core machine extra processes cost more than they save for cheap envs (README, benchmarks/).
_target_: torchrl.collectors.MultiSyncCollector
num_workers: 2
update_at_each_batch: true  # sync weights before each collection: every segment is on-policy
cat_results: stack          # [worker, env copy, time]: time stays the last dim for the value estimator
num_threads: ${trainer.torch_threads}  # the training process's threads (TorchRL's default: cores - workers)
auto_register_policy_transforms: false  # the agent's env_transforms are already in each worker's env
