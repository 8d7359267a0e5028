# @package _global_
# Pinball with the values the paper's text states, where they differ from the defaults (the
# authors' code values, which produced the paper's table; conf/env/pinball.yaml):
#   python -m srs_torchrl.train experiment=paper_text_pinball shaping=hsrs
# This learner (lr 0.01, no step normalisation) diverges: jobs end on the NaN stop
# (docs/results/pinball_authors_1_10/README.md).
defaults:
  - override /env: pinball
  - override /agent: pinball

reproduces: paper
agent:
  lr: 0.01               # "learning rate 0.01" (the authors' code: 0.001)
  normalize_step: false  # the text states no normalisation (the authors' code divides by ||phi||)
env:
  reward_mode: paper     # -1 without force, -5 with force, +10000 at the target (the authors': +10000 only)
  eta: 100.0             # the text's best of the grid 10 ... 10000 (the authors' code: 1000)
  nrs_eta: 100.0
