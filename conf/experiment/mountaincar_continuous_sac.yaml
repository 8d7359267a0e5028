# @package _global_
# MountainCarContinuous-v0 with SAC, the continuous task of issue 24 (docs/results/mountaincar_continuous_sac):
# SAC with RL Zoo's values (agent=mountaincar_continuous) without shaping and with HSRS over the human
# series left hill -> right slope (env.subgoal_files.human, eta 1.0), 3 runs x 40 episodes each (the
# preset's 5 x 50 did not fit beside the other jobs of the day). No paper numbers: the paper has no such domain.
#   python -m srs_torchrl.train experiment=mountaincar_continuous_sac
#   python -m srs_torchrl.report multirun/<date>/<time> --out docs/results/mountaincar_continuous_sac
defaults:
  - override /env: mountaincar_continuous

reproduces: null
runs: 3
episodes: 40

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      shaping: none,hsrs
