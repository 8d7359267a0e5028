# CartPole-v1: the sanity check of the Gymnasium path (return per episode, 500 at most).
#   python -m srs_torchrl.train env=cartpole agent=dqn
defaults:
  - gym
  - _self_

id: CartPole-v1
num_envs: 8          # 8 copies: the same learning per frame as RL Zoo's 1, 8x fewer TorchRL env steps
runs: 3
episodes: 300
metrics:
  measure: return
  thresholds: [100, 200, 450]
  smoothing: 10
  asymptotic_window: 20
