# @package _global_
# The paper's four-rooms comparison as its text states it: the base learner (SARSA), HSRS, RSRS
# and NRS with 100 runs per series, 1000 episodes, lr 0.01, eta 0.01 (NRS 0.01), slip 0.33, as
# one Hydra multirun of four jobs, two at a time (both cores):
#   python -m srs_torchrl.train experiment=paper_fourrooms
#   python -m srs_torchrl.report outputs/multirun/<date>/<time>
# The authors' code values instead: experiment=paper_fourrooms_authors.
defaults:
  - paper_text_fourrooms    # the text's values (lr, eta, slip / reward, normalisation)
  - override /env: fourrooms
  - override /agent: fourrooms
  - override /hydra/launcher: joblib


hydra:
  mode: MULTIRUN
  launcher:
    n_jobs: 2
  sweeper:
    params:
      shaping: none,hsrs,rsrs,nrs
