# The learner of the FetchReach sanity check (selected by env=fetchreach): DDPG as in ddpg.yaml,
# the same trainer and update, except:
# - random_eps 1.0: the exploring episodes act uniformly at random. DDPG learns off-policy, so
#   the greedy test policy still shows whether the critic and actor learn from the stored
#   transitions. With Baselines' behaviour policy (random_eps 0.3 around the actor) the actor's
#   early drift (|a| ~ 0.05-0.08 in one direction, ~0.15 m per episode) carries exploration away
#   from goals more than ~0.15 m off, so whether a run learns at all depends on its goal
#   (docs/benchmarks_pickplace.md); random_eps=0.3 restores it.
# - cycles 10 per epoch (instead of 50): 2,000 env steps per run and epoch with 2 workers.
defaults:
  - ddpg
  - _self_

random_eps: 1.0
cycles: 10
test_rollouts: 5
