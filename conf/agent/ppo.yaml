# PPO (TorchRL's ClipPPOLoss + GAE) with the values of TorchRL's own MuJoCo example,
# sota-implementations/ppo/config_mujoco.yaml: MLP [64, 64] (tanh), Adam lr 3e-4, 2048 frames per batch,
# 10 epochs of mini-batches of 64, gamma 0.99, GAE lambda 0.95, clip 0.2, critic coefficient 0.25,
# no entropy bonus, l2 critic loss, normalised advantages, gradient norm clipped at 0.5.
# (The example anneals the learning rate over its frame budget; an episode budget has none: constant here.)
#   python -m srs_torchrl.train env=gym env.id=Pendulum-v1 agent=ppo
defaults:
  - ppo_schema
  - _self_

name: ppo
gamma: 0.99
lr: 3.0e-4
hidden: [64, 64]
frames_per_batch: 2048
epochs: 10
mini_batch_size: 64
gae_lambda: 0.95
clip_epsilon: 0.2
entropy_coeff: 0.0
critic_coeff: 0.25
loss_critic_type: l2
normalize_advantage: true
max_grad_norm: 0.5
