# DQN (TorchRL's DQNLoss, l2 loss, HardUpdate) with the values of TorchRL's own CartPole example,
# sota-implementations/dqn/config_cartpole.yaml and utils_cartpole.py (pytorch/rl@3fd60d47): MLP
# [120, 84] (ReLU), Adam lr 2.5e-4, gamma 0.99, buffer 10000, batch 128, 10 frames per batch and
# loss.num_updates 1 gradient step per batch (0.1 per frame; the newest version, @05dda00a, collects 1000
# frames and takes 100 steps: the same ratio), 10000 random frames first, epsilon 1.0 -> 0.05 over
# 250000 frames (EGreedyModule stepped by the frames of each batch), hard_update_freq 50:
# HardUpdate(value_network_update_interval=50) stepped after every gradient step, as here (TorchRL's
# HardUpdate copies on every 51st call, in the example too). The example is plain DQN (DQNLoss's
# default); this preset is Double DQN (double_dqn=true, the learner the package names), and
# double_dqn=false gives the example exactly. Its optim.max_grad_norm: 10 is never read
# by dqn_cartpole.py (no clipping), hence null. frames_per_batch is rounded up to a multiple of
# env.num_envs (env=gym's 8 copies: 16 frames, 1.6 gradient steps per batch on average).
#   python -m srs_torchrl.train env=gym env.id=CartPole-v1 agent=dqn
defaults:
  - dqn_schema
  - _self_

name: dqn
gamma: 0.99
lr: 2.5e-4
hidden: [120, 84]
double_dqn: true     # the example: false (see above)
buffer_size: 10000
batch_size: 128
frames_per_batch: 10     # env steps of all copies per collector batch
utd: 0.1                 # gradient steps per collected frame (num_updates / frames_per_batch)
init_random_frames: 10000
eps_start: 1.0
eps_end: 0.05
annealing_frames: 250000
target_update: hard      # hard (HardUpdate) | soft (SoftUpdate, tau)
target_interval: 50      # HardUpdate's interval in gradient steps (it copies every interval + 1)
tau: 0.005
max_grad_norm: null
