# The paper's learner for four-rooms (selected by env=fourrooms): tabular SARSA as in sarsa.yaml.
defaults:
  - sarsa
  - _self_
