# The learner of FetchPush (selected by env=fetchpush): DDPG + HER ('future', k 4) with Baselines'
# defaults (ddpg.yaml: 50 cycles of 40 batches of 256 per epoch), one episode of every env worker
# per cycle.
defaults:
  - ddpg
  - _self_

her: future
replay_k: 4
rollouts_per_cycle: 1
