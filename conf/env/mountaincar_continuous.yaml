# MountainCarContinuous-v0: reward 100 at the flag, minus 0.1 * action^2 per step (sparse: a return above
# 0 needs the flag), 999-step limit; the continuous task for SAC.
#   python -m srs_torchrl.train env=mountaincar_continuous              # agent=mountaincar_continuous: RL Zoo's values
#   python -m srs_torchrl.train env=mountaincar_continuous agent=sac    # TorchRL's SAC example values
#   python -m srs_torchrl.train env=mountaincar_continuous shaping=hsrs shaping.subgoals=srs_torchrl/data/mountaincar/human_subgoals.yaml
defaults:
  - gym
  - _self_

id: MountainCarContinuous-v0
num_envs: 1          # RL Zoo's SAC (hyperparams/sac.yml) uses 1 (the default)
runs: 5
subgoal_files: {human: data/mountaincar/human_subgoals.yaml}   # shaping=hsrs: left hill, right slope
eta: 1.0             # HSRS eta: the paper's rule of thumb, a hundredth of the goal reward (100); not grid-searched
episodes: 50         # our budget (RL Zoo's: 5e4 frames, about 50 episodes while the flag is not found)
metrics:
  measure: success   # reached the flag (terminated)
  thresholds: [0.5, 0.9]
  smoothing: 5
  asymptotic_window: 10
  success: terminated
