# DQN on CartPole-v1 with RL Zoo's tuned values (rl-baselines3-zoo hyperparams/dqn.yml, CartPole-v1):
# MLP [256, 256], lr 2.3e-3, batch 64, buffer 100000, 1000 random frames, train every 256 frames with
# 128 gradient steps (utd 0.5), epsilon 1.0 -> 0.04 over 16% of its 5e4 frames (8000), target
# update every 10 env steps (SB3 counts env steps: 5 gradient steps here).
#   python -m srs_torchrl.train env=cartpole
defaults:
  - dqn
  - _self_

lr: 2.3e-3
hidden: [256, 256]
buffer_size: 100000
batch_size: 64
frames_per_batch: 256
utd: 0.5
init_random_frames: 1000
eps_end: 0.04
annealing_frames: 8000
target_interval: 5
