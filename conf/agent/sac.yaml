# SAC (TorchRL's SACLoss, twin Q, learned temperature) with the values of TorchRL's own example,
# sota-implementations/sac/config.yaml and utils.py (pytorch/rl@76f91e34; the same values @0fb95466):
# MLPs [256, 256] (ReLU) for the actor and each Q(s, a), Adam lr 3e-4, gamma 0.99, l2 loss, buffer 1e6,
# batch 256, 1000 frames per batch, utd_ratio 1.0 (frames_per_batch x utd_ratio gradient steps per
# batch), 25000 random frames first (learning starts once 25000 frames are collected),
# SoftUpdate(eps=target_update_polyak 0.995, i.e. tau 0.005) after every gradient step, alpha_init 1.0
# (alpha's Adam at lr 3e-4). Not reproduced: the example's actor scale (NormalParamExtractor with
# scale_lb 0.1; ours the default 1e-4) and its single env (env_per_collector 1; env=gym runs 8 copies).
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
