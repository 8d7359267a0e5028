# @package _global_
# The paper's pick-and-place comparison (DDPG + HER, HSRS, RSRS, NRS, each with HER) at the
# folded multi-worker configuration of experiment=fetchpush_folded: 16 env workers of one episode
# per cycle, batches of 2048, one run per job, 25 epochs (2 h 04-08 min per job here, one per core). More
# runs per method are more jobs with other seeds; the report pools them:
#   python -m srs_torchrl.train experiment=pickplace_folded seed=0
#   python -m srs_torchrl.train experiment=pickplace_folded seed=1 hydra.sweep.dir=<the same folder>/seed1
#   python -m srs_torchrl.report <folder>
# With a free core per job, agent.rollouts=async runs the rollouts beside the gradient steps (one cycle
# behind): an epoch 155 s instead of 200 s here (docs/benchmarks_pickplace.md).
defaults:
  - override /env: pickplace
  - override /agent: pickplace

runs: 1
epochs: 25
env:
  workers: 16
  parallel: false
  metrics:
    asymptotic_window: 5   # the mean test success over the last 5 epochs (the paper: 11 of 200)
agent:
  batch_size: 2048

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      shaping: none,hsrs,rsrs,nrs
