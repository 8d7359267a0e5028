# @package _global_
# The paper's pinball eta grid (10, 100, 1000, 10000) for the three shaping methods:
#   python -m srs_torchrl.train experiment=eta_grid_pinball
#   python -m srs_torchrl.report outputs/multirun/<date>/<time>
defaults:
  - paper_text_pinball    # the text's values (lr, eta, slip / reward, normalisation)
  - override /env: pinball
  - override /agent: pinball

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      shaping: hsrs,rsrs,nrs
      shaping.eta: 10,100,1000,10000
