# FetchReach-v4 made single-goal: the sanity check of the DDPG trainer (no subgoals: shaping=none).
#   python -m srs_torchrl.train env=fetchreach shaping=none runs=1 epochs=5 env.workers=2
defaults:
  - pickplace
  - _self_

name: fetchreach
gym_id: FetchReach-v4   # 10-dim observation (gripper only); the goal is fixed per run
epochs: 10
