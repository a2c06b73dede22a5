# metrics.csv plus a W&B run per member, grouped by the run directory (rlpipe/trackers.py).
# No network: WANDB_MODE=offline (runs under <member dir>/wandb/, `wandb sync` uploads them later).
defaults:
  - logger_schema
  - _self_

name: wandb
requires: wandb
backend:
  _target_: rlpipe.trackers.WandbLogger
  project: rlpipe
  group: null
  id: null
  log_env_packages: false       # the logged config has the versions (versions.*)
  reinit: create_new            # one W&B run per member in one process
  settings:
    console: "off"              # train.log has the console; K members would each capture it
    quiet: true
