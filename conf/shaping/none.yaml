# The base learner: no shaping.
defaults:
  - shaping_schema
  - _self_

name: none
potential: none
eta: 0.0
