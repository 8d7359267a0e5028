# @package _global_
# The paper's pinball comparison: the base actor-critic (AC), HSRS, RSRS and NRS with the
# paper's runs (100 per series), episodes (250) and eta (100), as one Hydra multirun:
#   python -m srs_torchrl.train experiment=paper_pinball
#   python -m srs_torchrl.report outputs/multirun/<date>/<time>
defaults:
  - override /env: pinball
  - override /agent: pinball

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      shaping: none,hsrs,rsrs,nrs
