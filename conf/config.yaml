# Entry config of src/train.py. Groups mirror src/rlpipe: algo/ -> rlpipe/algos/<name>.py,
# env/ -> rlpipe/envs.py, collector/ -> a TorchRL collector, logger/ -> rlpipe/trackers.py.
defaults:
  - config_schema      # rlpipe/schema.py: every key's type, default, doc and range
  - algo: dqn
  - env: mountaincar
  - collector: sync
  - logger: csv
  - _self_
  - optional tuned: ${algo}_${env}  # settings for one algo/env pair, where measured better (conf/tuned/)
  - experiment: null   # named, exact recipes (e.g. mountaincar_dqn_tutorial); they override tuned/

# Every key's default, doc and range (seed, num_seeds, device, trainer.*, ...) is rlpipe/schema.py's
# Config and TrainerConfig: their one home. This file holds the groups' defaults and Hydra's settings.

hydra:
  callbacks:
    output_dir_check:   # an unwritable output directory is one line, not a traceback
      _target_: rlpipe.hydra_callbacks.OutputDirCheck
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}  # microseconds: runs started in the same second get their own
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
    subdir: ${hydra.job.num}
  job:
    chdir: false
