# @package _global_
# Four-rooms with the values the paper's text states, where they differ from the defaults (the
# authors' code values, which produced the paper's table; conf/env/fourrooms.yaml):
#   python -m srs_torchrl.train experiment=paper_text_fourrooms shaping=hsrs
# With these values the table is not reproduced below 300 steps (docs/results/fourrooms_paper).
defaults:
  - override /env: fourrooms
  - override /agent: fourrooms

reproduces: paper
agent:
  lr: 0.01               # "learning rate 0.01" (the authors' code: 0.25)
env:
  slip: 0.3333333333333333  # "the action failed with probability 0.33" (the authors' code: 0)
  eta: 0.01              # the text's best of the grid 0.01 ... 100 (the authors' code: 0.1)
  nrs_eta: 0.01
