# @package _global_
# The paper's four-rooms comparison: the base learner, HSRS, RSRS and NRS with the paper's
# runs (100 per series), episodes (1000) and eta (0.01), as one Hydra multirun:
#   python -m srs_torchrl.train experiment=paper_fourrooms
#   python -m srs_torchrl.report outputs/multirun/<date>/<time>
defaults:
  - override /env: fourrooms

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      shaping: none,hsrs,rsrs,nrs
