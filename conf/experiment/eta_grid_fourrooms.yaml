# @package _global_
# The paper's four-rooms eta grid (0.01, 0.1, 1, 10, 100) for the three shaping methods:
#   python -m srs_torchrl.train experiment=eta_grid_fourrooms
#   python -m srs_torchrl.report outputs/multirun/<date>/<time>     # writes eta_grid_fourrooms.png
defaults:
  - override /env: fourrooms

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      shaping: hsrs,rsrs,nrs
      shaping.eta: 0.01,0.1,1,10,100
