# PPO on MiniGrid DoorKey with RL Zoo's values (rl-baselines3-zoo hyperparams/ppo.yml,
# MiniGrid-DoorKey-5x5-v0 (&minigrid-defaults) @208b6fdf; the same values @00128b5d): n_envs 8 x n_steps
# 128 per batch (1024 frames), batch_size 64, n_epochs 10, lr 2.5e-4 (constant), gamma 0.99, GAE lambda
# 0.95, clip 0.2, ent_coef 0.0, 1e5 frames. The entry keeps SB3 PPO's defaults: vf_coef 0.5,
# max_grad_norm 0.5, MLPs [64, 64] (tanh) for policy and value, normalised advantages, Adam eps 1e-5
# (inherited from ppo.yaml; the values match).
# Not reproduced: normalize: true (VecNormalize of observations and rewards; env.obs_scale 0.1 here, no
# reward scaling), minigrid.wrappers.FlatObsWrapper (image + mission; here the 7x7x3 image alone) and
# SB3's orthogonal initialisation.
#   python -m srs_torchrl.train env=doorkey
defaults:
  - ppo
  - _self_

lr: 2.5e-4
frames_per_batch: 1024
mini_batch_size: 64
critic_coeff: 0.5
