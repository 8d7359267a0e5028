# DQN on CartPole-v1 with RL Zoo's values (rl-baselines3-zoo hyperparams/dqn.yml, CartPole-v1, @ce95481b;
# unchanged in later versions): MLP [256, 256], lr 2.3e-3, gamma 0.99, batch 64, buffer 100000, 1000
# random frames (learning_starts), train every 256 frames (train_freq) with 128 gradient steps (utd
# 0.5), epsilon 1.0 -> 0.04 over 16% of its 5e4 frames (8000), n_envs 1 (not set: the default). The
# entry keeps SB3 DQN's defaults (stable_baselines3/dqn/dqn.py): plain DQN (max of the target net, no
# double), gradient norm clipped at 10, tau 1 (a hard copy of the target).
# Its target_update_interval 10 counts env steps, checked only while collecting (DQN._on_step), when the
# online net does not change: the target is copied once per 256-frame collection, i.e. before each
# burst of 128 gradient steps. target_interval 127 does the same here (TorchRL's HardUpdate copies on
# every (interval + 1)-th gradient step: after the 128th step of each batch).
# Not reproduced: SB3's Huber (smooth_l1) loss; DQNLearner's loss is l2.
#   python -m srs_torchrl.train env=cartpole
defaults:
  - dqn
  - _self_

lr: 2.3e-3
hidden: [256, 256]
double_dqn: false
buffer_size: 100000
batch_size: 64
frames_per_batch: 256
utd: 0.5
init_random_frames: 1000
eps_end: 0.04
annealing_frames: 8000
target_interval: 127
max_grad_norm: 10.0
