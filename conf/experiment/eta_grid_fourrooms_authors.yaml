# @package _global_
# The paper's four-rooms eta grid (0.01, 0.1, 1, 10, 100 for HSRS, RSRS and NRS) with the
# authors' code values (the domain's defaults; see experiment=paper_fourrooms_authors for the
# sources), two jobs at a time:
#   python -m srs_torchrl.train experiment=eta_grid_fourrooms_authors
defaults:
  - override /env: fourrooms
  - override /agent: fourrooms
  - override /hydra/launcher: joblib

reproduces: authors

hydra:
  mode: MULTIRUN
  launcher:
    n_jobs: 2
  sweeper:
    params:
      shaping: hsrs,rsrs,nrs
      shaping.eta: 0.01,0.1,1,10,100
