# The authors' learner for pick-and-place (selected by env=pickplace): DDPG as in ddpg.yaml with
# hindsight replay as their her_rs run had it (learn(replay_strategy='future'), replay_k 4), and
# the counts of their 6 MPI workers folded into one learner per run:
# - rollouts_per_cycle 1: each worker ran one env (rollout_batch_size = env.num_envs = 1), so a
#   cycle is 6 episodes (env.workers = 6);
# - batch_size 1536 = 6 x 256: every worker sampled 256 transitions from its own buffer and
#   MpiAdam averaged the 6 gradients, i.e. the gradient of the mean loss over 1536;
# - buffer_size 3000000: each worker's buffer (1e6) never filled (500k transitions each), so
#   the run keeps all its 3 M transitions (about 0.9 GB per run at the end).
defaults:
  - ddpg
  - _self_

her: future
replay_k: 4
rollouts_per_cycle: 1
batch_size: 1536
buffer_size: 3000000
