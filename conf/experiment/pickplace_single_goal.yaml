# @package _global_
# Pick-and-place as the paper's text describes it: single-goal (the goal and the object's start
# fixed within a run, drawn from its seed), DDPG without hindsight replay, ten workers with
# Baselines' two rollouts each per cycle, batches of 256 from a 1 M buffer, 200 epochs.
#   python -m srs_torchrl.train experiment=pickplace_single_goal shaping=hsrs
defaults:
  - override /env: pickplace
  - override /agent: pickplace

env:
  goal: single
  workers: 10
agent:
  her: none
  rollouts_per_cycle: 2
  batch_size: 256
  buffer_size: 1000000
