# MiniGrid DoorKey-5x5 (the `minigrid` package: pip install -e ".[minigrid]"): pick up the key, open the
# door, reach the goal; reward 1 - 0.9 * steps / max_steps at the goal, 0 otherwise (a sparse task).
# The policy sees the 7x7x3 egocentric grid codes, flattened (147 numbers, scaled by 0.1); RL Zoo's
# FlatObsWrapper also appends the mission string, one-hot encoded.
#   python -m srs_torchrl.train env=doorkey agent=ppo shaping=none
#   python -m srs_torchrl.train env=doorkey env.id=MiniGrid-DoorKey-8x8-v0 episodes=2000
defaults:
  - gym
  - _self_

id: MiniGrid-DoorKey-5x5-v0
imports: [minigrid]
wrappers: [minigrid.wrappers:ImgObsWrapper, gymnasium.wrappers:FlattenObservation]
num_envs: 8          # RL Zoo's n_envs for MiniGrid (hyperparams/ppo.yml, &minigrid-defaults)
obs_scale: 0.1       # grid codes 0..10 -> 0..1 (RL Zoo's normalize: true is VecNormalize: observations and rewards)
runs: 10
episodes: 1500       # our budget (RL Zoo's is 1e5 frames, n_timesteps)
metrics:
  measure: success   # reached the goal (terminated) before the time limit (250 steps on 5x5)
  thresholds: [0.5, 0.8, 0.9]
  smoothing: 20
  asymptotic_window: 100
  success: terminated
