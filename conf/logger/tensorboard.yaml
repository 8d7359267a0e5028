# TensorBoard events under <job dir>/tb (torchrl's TensorboardLogger): tensorboard --logdir outputs
defaults:
  - logger_schema
  - _self_

name: tensorboard
log_interval: 50   # collector iterations between points
