# SAC (TorchRL's SACLoss, twin Q, learned temperature) with the values of TorchRL's own example,
# sota-implementations/sac/config.yaml: MLPs [256, 256] (ReLU), Adam lr 3e-4, gamma 0.99, buffer 1e6,
# batch 256, 1000 frames per batch, one gradient step per frame, 25000 random frames first, target
# polyak 0.995, alpha_init 1.0.
#   python -m srs_torchrl.train env=gym env.id=Pendulum-v1 agent=sac
defaults:
  - sac_schema
  - _self_

name: sac
gamma: 0.99
lr: 3.0e-4
hidden: [256, 256]
buffer_size: 1000000
batch_size: 256
frames_per_batch: 1000
utd: 1.0
init_random_frames: 25000
polyak: 0.995
alpha_init: 1.0
num_qvalue_nets: 2
max_grad_norm: null
