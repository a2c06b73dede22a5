# One TorchRL collector in the training process, stepping env.num_envs copies per call.
_target_: torchrl.collectors.Collector
track_traj_ids: false   # nothing downstream reads trajectory ids; skipping them saves ~15% per batch
auto_register_policy_transforms: false  # DQN's policy keeps no recurrent state
