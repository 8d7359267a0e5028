# @package _global_
# RSRS on MiniGrid DoorKey-5x5 for experiment=minigrid_doorkey: the 10 shipped random series of 3 cells
# (env.subgoal_files.random, drawn by srs_torchrl.envs.minigrid_predicates.random_doorkey_subgoals), one
# run each (10 learnings, as the other cells' 10 runs), PPO and Double DQN.
#   python -m srs_torchrl.train experiment=minigrid_doorkey_rsrs
defaults:
  - override /env: doorkey
  - override /shaping: rsrs

reproduces: null
runs: 1

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      agent: doorkey,doorkey_dqn
