# The paper's learner for pick-and-place (selected by env=pickplace): DDPG as in ddpg.yaml.
defaults:
  - ddpg
  - _self_
