# No TensorBoard events (CSV/JSON outputs are always written).
defaults:
  - logger_schema
  - _self_

name: none
