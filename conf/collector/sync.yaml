# One TorchRL collector in the training process, stepping env.num_envs copies per call.
_target_: torchrl.collectors.Collector
track_traj_ids: false   # nothing downstream reads trajectory ids; skipping them saves ~15% per batch
return_same_td: true    # no copy per batch: the trainer consumes each batch before the next is collected
auto_register_policy_transforms: false  # the MLP policies keep no recurrent state
