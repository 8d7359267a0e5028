# The learner of the FetchReach sanity check (selected by env=fetchreach): DDPG as in ddpg.yaml.
defaults:
  - ddpg
  - _self_
