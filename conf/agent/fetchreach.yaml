# The learner of the FetchReach sanity check (selected by env=fetchreach): DDPG as in ddpg.yaml,
# the same trainer and update, except:
# - random_eps 1.0: the exploring episodes act uniformly at random. DDPG learns off-policy, so
#   the greedy test policy still shows whether the critic and actor learn from the stored
#   transitions. With Baselines' behaviour policy (random_eps 0.3 around the actor) the actor's
#   learned drift (|a| ~ 0.05-0.08 in one direction, 0.15-0.2 m per episode) carries exploration
#   away from the goal; the goals 0.19 and 0.22 m away were never found, so whether a run learns
#   at all depends on its goal (docs/benchmarks_pickplace.md). random_eps=0.3 restores Baselines'.
# - cycles 10 per epoch (instead of 50): 2,000 env steps per run and epoch with 2 workers.
defaults:
  - ddpg
  - _self_

random_eps: 1.0
cycles: 10
test_rollouts: 5
