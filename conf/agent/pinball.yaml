# The paper's learner for pinball (selected by env=pinball): the actor-critic of actor_critic.yaml.
defaults:
  - actor_critic
  - _self_
