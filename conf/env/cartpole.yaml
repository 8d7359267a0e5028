# CartPole-v1: the sanity check of the Gymnasium path (return per episode, 500 at most).
#   python -m srs_torchrl.train env=cartpole agent=dqn
defaults:
  - gym
  - _self_

id: CartPole-v1
num_envs: 1
runs: 3
episodes: 300
metrics:
  measure: return
  thresholds: [100, 200, 450]
  smoothing: 10
  asymptotic_window: 20
