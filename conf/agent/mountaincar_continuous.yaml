# SAC on MountainCarContinuous-v0 with RL Zoo's values where TorchRL's SAC has them
# (rl-baselines3-zoo hyperparams/sac.yml, MountainCarContinuous-v0): MLP [64, 64], lr 3e-4, buffer
# 50000, batch 512, train every 32 frames with 32 gradient steps, gamma 0.9999, tau 0.01, no random
# warm-up, entropy coefficient 0.1 (here the initial alpha, then learned). RL Zoo also uses gSDE
# (state-dependent exploration), which TorchRL's SAC has not: without it the flag is found less often.
#   python -m srs_torchrl.train env=mountaincar_continuous
defaults:
  - sac
  - _self_

hidden: [64, 64]
buffer_size: 50000
batch_size: 512
frames_per_batch: 32
utd: 1.0
init_random_frames: 0
gamma: 0.9999
polyak: 0.99
alpha_init: 0.1
