# Synchronous collection (rlpipe/collectors.py): every batch is gathered with the trainer's current
# weights, then the trainer updates. num_workers=1 steps env.num_envs copies in this process (TorchRL
# `Collector`); num_workers=N starts N worker processes (TorchRL `MultiSyncCollector`), each with
# its own env.num_envs copies, so an update sees N x env.num_envs x steps frames.
# On this 2-core machine worker processes cost more than they save (docs/benchmarks.md "Workers: A2C
# LunarLanderContinuous frames per second").
_target_: rlpipe.collectors.make_collector
num_workers: 1
in_process:
  device: ${device}       # policy, env and batch on one device: the batch carries it, so neither the collector
                          # (each step) nor the buffer's write casts it again (measured: collector call + write, 1.95 -> 1.73 ms)
  track_traj_ids: false   # nothing downstream reads trajectory ids; skipping them saves ~15% per batch
  return_same_td: true    # no copy per batch: the trainer consumes each batch before the next is collected
  auto_register_policy_transforms: false  # the agent's env_transforms are already in the env
workers:
  update_at_each_batch: true  # weights pushed to every worker before each batch: every segment on-policy
  cat_results: stack          # [worker, env copy, time]: time stays the last dim for the value estimator
  num_threads: ${trainer.torch_threads}  # the training process's threads (TorchRL's default: cores - workers)
  auto_register_policy_transforms: false
