# PPO on MiniGrid DoorKey with RL Zoo's values (rl-baselines3-zoo hyperparams/ppo.yml,
# MiniGrid-DoorKey-5x5-v0): 8 envs x 128 steps per batch (1024 frames), batch 64, 10 epochs,
# lr 2.5e-4, gamma 0.99, GAE lambda 0.95, clip 0.2, no entropy bonus; SB3's vf_coef 0.5 and
# max_grad_norm 0.5.
#   python -m srs_torchrl.train env=doorkey
defaults:
  - ppo
  - _self_

lr: 2.5e-4
frames_per_batch: 1024
mini_batch_size: 64
critic_coeff: 0.5
