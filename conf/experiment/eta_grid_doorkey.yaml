# @package _global_
# The eta grid of HSRS on MiniGrid DoorKey-5x5 with PPO (docs/results/minigrid_doorkey_eta_grid): eta
# 0.01, 0.1, 1 (the paper's grid step, around a hundredth of the goal reward <= 1), 3 runs x 300
# episodes each, Phi(goal) = 0. The preset's eta 0.1 (conf/env/doorkey.yaml) is this grid's best.
# With shaping.terminal_potential=authors (never zeroed): docs/results/minigrid_doorkey_eta_grid_tpa.
#   python -m srs_torchrl.train experiment=eta_grid_doorkey
defaults:
  - override /env: doorkey
  - override /agent: doorkey
  - override /shaping: hsrs

reproduces: null
runs: 3
episodes: 300

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      shaping.eta: 0.01,0.1,1
