# FetchReach-v4 made single-goal: the sanity check of the DDPG trainer (no subgoals: shaping=none).
#   python -m srs_torchrl.train env=fetchreach        # 4 runs x 2 workers x 16 epochs, ~10 min on 2 cores
# Measured (docs/benchmarks_pickplace.md): every run at test success rate 1.0 by epoch 12
# (24,000 env steps per run) with the behaviour policy of agent/fetchreach.yaml.
defaults:
  - pickplace
  - override /shaping@_global_.shaping: none   # no subgoals for this task; shaping=<option> on the command line still wins
  - _self_

name: fetchreach
gym_id: FetchReach-v4   # 10-dim observation (gripper only); the goal is fixed per run
runs: 4                 # four goals (tasks) per job
workers: 2              # env workers per run
parallel: false         # SerialEnv: on a small machine worker processes cost more than they save
epochs: 16
