# metrics.csv plus TensorBoard event files under <run dir>/tensorboard/.
backend:
  _target_: torchrl.record.loggers.TensorboardLogger
  exp_name: tensorboard
