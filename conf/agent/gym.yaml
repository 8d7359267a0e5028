# env=gym's learner when agent= is not given: PPO (discrete and continuous actions).
defaults:
  - ppo
  - _self_
