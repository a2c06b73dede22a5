# Ray workers (rlpipe/collectors.py, TorchRL RayCollector): num_workers Ray actors, each stepping its
# own env.num_envs copies with the weights pushed after every batch; an update sees
# num_workers x env.num_envs x steps frames, as with collector.num_workers on the local collector.
# Needs the ray extra: pip install -e ".[ray]". The workers' output goes to Ray's session logs, not the
# console: one line names them at start-up (rlpipe/collectors.py, RAY_QUIET_INIT).
_target_: rlpipe.collectors.make_ray_collector
num_workers: 2
ray_address: null   # null: start a local Ray with num_cpus; "auto" or host:port: join a running cluster
num_cpus: null      # local Ray's CPUs (null: all of this machine's)
cpus_per_worker: null  # each actor's CPU request (null: 1 on a cluster; locally num_cpus / num_workers, at most 1)
worker_options:     # passed to each worker's TorchRL Collector
  track_traj_ids: false
  auto_register_policy_transforms: false  # the agent's env_transforms are already in each worker's env
