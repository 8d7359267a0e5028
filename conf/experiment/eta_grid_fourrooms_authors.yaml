# @package _global_
# The paper's four-rooms eta grid (0.01, 0.1, 1, 10, 100 for HSRS, RSRS and NRS) with the
# authors' code values of experiment=paper_fourrooms_authors (lr 0.25, temperature 0.01,
# deterministic moves; see that file for the sources), two jobs at a time:
#   python -m srs_torchrl.train experiment=eta_grid_fourrooms_authors
defaults:
  - override /env: fourrooms
  - override /agent: fourrooms
  - override /hydra/launcher: joblib

reproduces: authors
agent:
  lr: 0.25
  temperature: 0.01
env:
  slip: 0.0

hydra:
  mode: MULTIRUN
  launcher:
    n_jobs: 2
  sweeper:
    params:
      shaping: hsrs,rsrs,nrs
      shaping.eta: 0.01,0.1,1,10,100
