# @package _global_
# The paper's four-rooms eta grid (0.01, 0.1, 1, 10, 100) for the three shaping methods:
#   python -m srs_torchrl.train experiment=eta_grid_fourrooms
#   python -m srs_torchrl.report outputs/multirun/<date>/<time>     # writes eta_grid_fourrooms.png
defaults:
  - paper_text_fourrooms    # the text's values (lr, eta, slip / reward, normalisation)
  - override /env: fourrooms

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      shaping: hsrs,rsrs,nrs
      shaping.eta: 0.01,0.1,1,10,100
