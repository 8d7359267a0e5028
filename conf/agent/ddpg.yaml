# DDPG with the defaults of OpenAI Baselines' her package (baselines/her/experiment/config.py,
# DEFAULT_PARAMS; replay_strategy none = no hindsight replay): the paper used "an OpenAI
# Baselines implementation for DDPG with default hyper-parameter settings".
defaults:
  - ddpg_schema
  - _self_

name: ddpg
gamma: 0.98             # her: 1 - 1 / T with T = 50 steps
hidden: 256             # 'hidden': 256 units per hidden layer
layers: 3               # 'layers': 3 hidden layers, actor and critic
actor_lr: 0.001         # 'pi_lr'
critic_lr: 0.001        # 'Q_lr'
polyak: 0.95            # 'polyak': target <- 0.95 target + 0.05 main, once per cycle
action_l2: 1.0          # 'action_l2': quadratic penalty on actions (relative to max_u)
max_u: 1.0              # 'max_u'
clip_obs: 200.0         # 'clip_obs': raw observations clipped before normalising
norm_eps: 0.01          # 'norm_eps': minimum std of the normaliser
norm_clip: 5.0          # 'norm_clip': normalised observations clipped to +-5
clip_return: true       # her: TD targets clipped to [-1 / (1 - gamma), 0], shifted by the potential's range
noise_eps: 0.2          # 'noise_eps': Gaussian action noise std (x max_u)
random_eps: 0.3         # 'random_eps': share of uniformly random actions
buffer_size: 1000000    # 'buffer_size': transitions per run (her: per MPI worker)
batch_size: 256         # 'batch_size': transitions per gradient step and run (her: per MPI worker)
cycles: 50              # 'n_cycles' per epoch
rollouts_per_cycle: 2   # 'rollout_batch_size': episodes of every env worker per cycle
batches: 40             # 'n_batches': gradient steps per cycle
test_rollouts: 10       # 'n_test_rollouts': greedy test episodes of every env worker per epoch
her_sampler: index      # her: index (draws episode/time indices, gathers only what a batch needs) | torchrl (HERReplayBuffer per run)
norm_goals: relabelled  # her: the normaliser sees relabelled goals, as Baselines' store_episode | stored
rollouts: sync          # sync (Baselines) | async: the next cycle's rollouts in a child process beside this cycle's
                        # gradient steps, one cycle of gradient steps behind | lagged: async's data in this process
