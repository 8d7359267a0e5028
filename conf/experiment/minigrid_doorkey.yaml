# @package _global_
# MiniGrid DoorKey-5x5, the harder benchmark of issue 24 (docs/results/minigrid_doorkey): PPO (RL Zoo's
# MiniGrid values, agent=doorkey) and Double DQN (agent=doorkey_dqn), each without shaping, with HSRS
# and with NRS over the human-obvious series key -> door -> goal (env.subgoal_files.human), the
# preset's 10 runs x 400 episodes, eta 0.1 (conf/env/doorkey.yaml). RSRS, 10 random series x 1 run,
# is experiment=minigrid_doorkey_rsrs. No paper numbers: the paper has no such domain.
#   python -m srs_torchrl.train experiment=minigrid_doorkey
#   python -m srs_torchrl.train experiment=minigrid_doorkey_rsrs
#   python -m srs_torchrl.report multirun/<date>/<time> multirun/<date>/<time> --out docs/results/minigrid_doorkey
defaults:
  - override /env: doorkey

reproduces: null

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      agent: doorkey,doorkey_dqn
      shaping: none,hsrs,nrs
