# @package _global_
# FetchPush + HER with Baselines' multi-worker setting folded into one learner: 16 env workers of
# one episode each per cycle and one gradient step on 16 x 128 = 2048 transitions (Plappert et al.
# 2018: 19 MPI workers x 2 episodes per cycle, gradients of 19 x 256 averaged), the same ratio of
# gradient steps to env steps as Baselines. One run per job (seeds as separate jobs); an epoch
# is 40,000 training env steps and 2,000 gradient steps, ~5-6 min on one core here, so 25 epochs
# fit in ~2.5 h (docs/benchmarks_pickplace.md has what it reached).
#   python -m srs_torchrl.train experiment=fetchpush_folded seed=0
defaults:
  - override /env: fetchpush
  - override /agent: fetchpush

runs: 1
epochs: 25
env:
  workers: 16
  parallel: false
agent:
  batch_size: 2048
