# SAC on MountainCarContinuous-v0 with RL Zoo's values where TorchRL's SAC has them
# (rl-baselines3-zoo hyperparams/sac.yml, MountainCarContinuous-v0, @c94924e5; the same @00128b5d):
# MLP [64, 64] (net_arch, actor and critics), lr 3e-4, buffer 50000, batch 512, train every 32 frames
# (train_freq) with 32 gradient steps (utd 1.0), gamma 0.9999, tau 0.01 (polyak 0.99, after every
# gradient step: SB3's target_update_interval 1), learning_starts 0 (no random warm-up), n_envs 1 (the
# default), 5e4 frames. Where SACLearner cannot follow: ent_coef 0.1 is a FIXED entropy coefficient
# in SB3 (a float, not 'auto'); SACLearner always learns alpha, so 0.1 is only its initial value here.
# SACLearner also waits for batch_size (512) frames in the buffer; SB3 trains after the first 32.
# Not reproduced: gSDE (use_sde, log_std_init -3.67), which TorchRL's SAC has not.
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
