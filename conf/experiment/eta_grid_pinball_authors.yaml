# @package _global_
# The paper's pinball eta grid (10, 100, 1000, 10000 for HSRS, RSRS and NRS) with the learner of
# the authors' code (the domain's defaults: lr 0.001 with the step divided by ||phi(s)||, rewards
# clipped to +10000 only; sources in experiment=paper_pinball_authors), two jobs at a time. The
# paper's text learner (lr 0.01, unnormalised; experiment=eta_grid_pinball) diverges.
#   python -m srs_torchrl.train experiment=eta_grid_pinball_authors runs=2   # the reduced scale of docs/results
#   python -m srs_torchrl.report outputs/multirun/<date>/<time>
defaults:
  - override /env: pinball
  - override /agent: pinball
  - override /hydra/launcher: joblib

reproduces: authors

hydra:
  mode: MULTIRUN
  launcher:
    n_jobs: 2
  sweeper:
    params:
      shaping: hsrs,rsrs,nrs
      shaping.eta: 10,100,1000,10000
