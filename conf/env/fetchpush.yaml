# FetchPush-v4 with hindsight replay: a second sanity domain of DDPG + HER (no subgoals).
#   python -m srs_torchrl.train env=fetchpush                         # 1 run x 2 workers x 50 epochs
#   python -m srs_torchrl.train env=fetchpush agent.her=none          # the same without hindsight replay
# Plappert et al. (2018) learn Push within tens of epochs with 19 MPI workers (here: one learner
# with 2 env workers); docs/benchmarks_pickplace.md has what this machine reached.
defaults:
  - pickplace
  - override /shaping@_global_.shaping: none   # no subgoals shipped for this task
  - _self_

name: fetchpush
gym_id: FetchPush-v4    # 25-dim observation (as pick-and-place), 3-dim goal (the object's target)
goal: multi
runs: 1
workers: 2
parallel: false
epochs: 50
