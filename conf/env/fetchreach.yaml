# FetchReach-v4 with hindsight replay: the sanity check of the DDPG + HER trainer (no subgoals).
#   python -m srs_torchrl.train env=fetchreach        # 3 runs x 2 workers x 5 epochs of 10 cycles
#   python -m srs_torchrl.train experiment=fetchreach_single_goal   # the earlier single-goal check, no HER
# Measured in docs/benchmarks_pickplace.md (test success rate per epoch).
defaults:
  - pickplace
  - override /shaping@_global_.shaping: none   # no subgoals for this task; shaping=<option> on the command line still wins
  - _self_

name: fetchreach
gym_id: FetchReach-v4   # 10-dim observation (gripper only), 3-dim goal
goal: multi
runs: 3                 # three independent learnings
workers: 2              # env workers per run: one cycle = 2 episodes (Baselines' rollout_batch_size 2, one CPU)
parallel: false         # FetchBatchEnv in this process: on a small machine worker processes cost more than they save
epochs: 5
