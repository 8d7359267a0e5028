# Double DQN on MiniGrid DoorKey: our values (RL Zoo has no DQN entry for MiniGrid). From SB3 DQN's
# defaults (stable_baselines3/dqn/dqn.py): lr 1e-4, a gradient step every 4 frames (train_freq 4,
# gradient_steps 1: utd 0.25), epsilon down to 0.05; from the PPO preset (agent=doorkey): MLP [64, 64]
# and gamma 0.99. Ours, for a budget of ~1e5 frames (RL Zoo's PPO n_timesteps for DoorKey-5x5):
# 1000 random frames first (SB3: learning_starts 100), epsilon annealed over the first 20000 frames
# (SB3: exploration_fraction 0.1 of the budget; the sparse goal needs longer here), a buffer that holds
# the whole budget (100000), batch 64 (SB3: 32), the target copied every 250 gradient steps
# (1000 frames; SB3's target_update_interval 10000 frames is a tenth of this budget).
# Not reproduced: SB3's Huber loss (DQNLearner's loss is l2), gradient norm clipped at 10 (kept).
#   python -m srs_torchrl.train env=doorkey agent=doorkey_dqn
defaults:
  - dqn
  - _self_

lr: 1.0e-4
hidden: [64, 64]
double_dqn: true
buffer_size: 100000
batch_size: 64
frames_per_batch: 64     # 8 steps of the 8 env copies
utd: 0.25
init_random_frames: 1000
eps_end: 0.05
annealing_frames: 20000
target_interval: 249     # HardUpdate copies every (interval + 1)-th gradient step: every 250
max_grad_norm: 10.0
