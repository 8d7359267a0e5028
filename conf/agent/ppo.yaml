# PPO (TorchRL's ClipPPOLoss + GAE) with the values of TorchRL's own MuJoCo example,
# sota-implementations/ppo/config_mujoco.yaml, ppo_mujoco.py and utils_mujoco.py (pytorch/rl@6a79e109;
# the same values @01c4f88a, where the file links to torchrl/trainers/agents/config_mujoco.yaml): MLPs
# [64, 64] (tanh), Adam lr 3e-4 (eps 1e-5), 2048 frames per batch, 10 epochs (ppo_epochs) of
# mini-batches of 64, gamma 0.99, GAE lambda 0.95, clip 0.2, critic coefficient 0.25, no entropy bonus,
# l2 critic loss, normalised advantages (normalize_advantage=True in the script).
# NOT from the example: max_grad_norm 0.5 (ppo_mujoco.py clips no gradient; 0.5 is SB3's PPO default
# and TorchRL's Atari PPO value): kept while a study runs with it.
# Not reproduced: the example anneals the learning rate over its frame budget (anneal_lr; an episode
# budget has none: constant here), normalises observations (VecNorm, clipped to [-10, 10]), learns a
# state-independent scale (AddStateIndependentNormalScale), initialises orthogonally (gain 1.0 policy,
# 0.01 value), recomputes GAE every epoch (here once per batch) and runs one env (env=gym runs 8).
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
