# Double DQN (TorchRL's DQNLoss, double_dqn=true) with the values of TorchRL's own CartPole example,
# sota-implementations/dqn/config_cartpole.yaml: MLP [120, 84], Adam lr 2.5e-4, gamma 0.99, buffer
# 10000, batch 128, 10 frames per batch, one gradient step per frame, 10000 random frames first,
# epsilon 1.0 -> 0.05 over 250000 frames, hard target update every 50 steps. (The example is plain
# DQN; double_dqn=false gives it exactly.)
#   python -m srs_torchrl.train env=gym env.id=CartPole-v1 agent=dqn
defaults:
  - dqn_schema
  - _self_

name: dqn
gamma: 0.99
lr: 2.5e-4
hidden: [120, 84]
double_dqn: true
buffer_size: 10000
batch_size: 128
frames_per_batch: 10     # env steps of all copies per collector batch
utd: 1.0                 # gradient steps per collected frame
init_random_frames: 10000
eps_start: 1.0
eps_end: 0.05
annealing_frames: 250000
target_update: hard      # hard (HardUpdate) | soft (SoftUpdate, tau)
target_interval: 50      # gradient steps between hard updates
tau: 0.005
max_grad_norm: null
