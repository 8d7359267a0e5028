# CartPole-v1: the sanity check of the Gymnasium path (return per episode, 500 at most).
#   python -m srs_torchrl.train env=cartpole               # agent=cartpole: RL Zoo's DQN values
#   python -m srs_torchrl.train env=cartpole agent=dqn     # TorchRL's CartPole example values
defaults:
  - gym
  - _self_

id: CartPole-v1
num_envs: 8          # 8 copies (RL Zoo's DQN uses 1): the same frames per batch and gradient steps per frame, 8x fewer batched steps
runs: 3
episodes: 300        # our budget (RL Zoo's DQN: 5e4 frames)
metrics:
  measure: return
  thresholds: [100, 200, 450]
  smoothing: 10
  asymptotic_window: 20
