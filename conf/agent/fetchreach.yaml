# The learner of the FetchReach sanity check (selected by env=fetchreach): DDPG + HER as in
# ddpg.yaml (Baselines' defaults: random_eps 0.3, noise_eps 0.2, batches 40 of 256) with
# Baselines' FetchReach value n_cycles 10 (DEFAULT_ENV_PARAMS) and one episode of every env
# worker per cycle (2 workers: Baselines' 2 episodes per cycle on one CPU).
defaults:
  - ddpg
  - _self_

her: future
replay_k: 4
cycles: 10
rollouts_per_cycle: 1
