# metrics.csv plus TensorBoard event files under <member dir>/tensorboard/.
defaults:
  - logger_schema
  - _self_

name: tensorboard
backend:
  _target_: torchrl.record.loggers.TensorboardLogger
  exp_name: tensorboard
