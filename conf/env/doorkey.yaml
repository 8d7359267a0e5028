# MiniGrid DoorKey-5x5 (the `minigrid` package: pip install -e ".[minigrid]"): pick up the key, open the
# door, reach the goal; reward 1 - 0.9 * steps / max_steps at the goal, 0 otherwise (a sparse task).
# The policy sees the 7x7x3 egocentric grid codes, flattened (147 numbers, scaled by 0.1); RL Zoo's
# FlatObsWrapper also appends the mission string, one-hot encoded.
#   python -m srs_torchrl.train env=doorkey agent=ppo shaping=none
#   python -m srs_torchrl.train env=doorkey env.id=MiniGrid-DoorKey-8x8-v0 episodes=2000
#   python -m srs_torchrl.train env=doorkey agent=doorkey_dqn shaping=hsrs shaping.subgoals=srs_torchrl/data/doorkey/human_subgoals.yaml
defaults:
  - gym
  - _self_

id: MiniGrid-DoorKey-5x5-v0
imports: [minigrid]
wrappers: [minigrid.wrappers:ImgObsWrapper, gymnasium.wrappers:FlattenObservation]
num_envs: 8          # RL Zoo's n_envs for MiniGrid (hyperparams/ppo.yml, &minigrid-defaults)
obs_scale: 0.1       # grid codes 0..10 -> 0..1 (RL Zoo's normalize: true is VecNormalize: observations and rewards)
runs: 10
episodes: 400        # our budget: base PPO reaches a smoothed success of 0.9 in ~150-200 episodes (RL Zoo's is 1e5 frames)
eta: 0.1             # HSRS/RSRS eta: a 3-run grid of PPO HSRS (0.01, 0.1, 1; docs/results/minigrid_doorkey); 1 never solves
subgoal_files:       # shaping.subgoals=human (HSRS, NRS: key, door, goal) | random (RSRS: 10 series of 3 cells; runs=1)
  human: data/doorkey/human_subgoals.yaml
  random: data/doorkey/random_subgoals.yaml
nrs_eta: 0.1         # NRS eta: the same value (the paper sets one eta for HSRS, RSRS and NRS), not grid-searched
metrics:
  measure: success   # reached the goal (terminated) before the time limit (250 steps on 5x5)
  thresholds: [0.5, 0.8, 0.9]
  smoothing: 20
  asymptotic_window: 100
  success: terminated
