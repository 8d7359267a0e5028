# MountainCarContinuous-v0: reward 100 at the flag, minus 0.1 * action^2 per step (sparse: a return above
# 0 needs the flag), 999-step limit; the continuous task for SAC.
#   python -m srs_torchrl.train env=mountaincar_continuous agent=sac shaping=none
defaults:
  - gym
  - _self_

id: MountainCarContinuous-v0
num_envs: 1
runs: 5
episodes: 50
metrics:
  measure: success   # reached the flag (terminated)
  thresholds: [0.5, 0.9]
  smoothing: 5
  asymptotic_window: 10
  success: terminated
