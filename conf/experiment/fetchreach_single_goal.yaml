# @package _global_
# The earlier DDPG sanity check (docs/benchmarks_pickplace.md): FetchReach-v4 made single-goal
# (one fixed goal per run), no hindsight replay, uniformly random exploring episodes
# (random_eps 1.0), 4 runs x 2 workers x 16 epochs of 10 cycles, ~10 min on 2 cores.
#   python -m srs_torchrl.train experiment=fetchreach_single_goal
defaults:
  - override /env: fetchreach
  - override /agent: fetchreach

env:
  goal: single
  runs: 4
  epochs: 16
agent:
  her: none
  random_eps: 1.0
  rollouts_per_cycle: 2
  test_rollouts: 5
