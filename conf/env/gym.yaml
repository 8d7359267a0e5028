# Any registered Gymnasium environment, learned by TorchRL's own losses (agent=dqn | ppo | sac):
#   python -m srs_torchrl.train env=gym env.id=CartPole-v1 agent=dqn shaping=none
#   python -m srs_torchrl.train env=gym env.id=MountainCar-v0 agent=dqn shaping=hsrs shaping.subgoals=my_subgoals.yaml
# docs/own_task.md: the keys, the subgoal file, the measures.
defaults:
  - gym_schema
  - override /shaping@_global_.shaping: none   # a new task has no shipped subgoals; shaping=hsrs shaping.subgoals=<file>
  - _self_

name: gym
id: ???              # the Gymnasium id, e.g. CartPole-v1 (required)
kwargs: {}           # passed to gymnasium.make(id, **kwargs)
imports: []          # modules that register the id (e.g. [minigrid])
wrappers: []         # 'module:Class' gymnasium wrappers, applied in order
num_envs: 8          # env copies per run (one SyncVectorEnv)
vector: sync         # sync | async (a process per copy)
max_steps: null      # episode time limit (max_episode_steps); null = the env's own
obs_scale: null      # observations multiplied by this
runs: 5              # independent learnings
episodes: 200        # episodes per run
eta: 1.0             # HSRS/RSRS eta
nrs_eta: 1.0         # NRS eta
subgoal_files: {}    # what shaping.subgoals=human | random names (a preset's shipped files; conf/env/doorkey.yaml)
achiever:
  kind: box          # the subgoal file's achiever takes precedence
metrics:
  measure: return    # return | success | steps
  thresholds: [0.0]  # time to threshold: first episode whose smoothed measure reaches each
  smoothing: 10      # moving-average window (episodes)
  asymptotic_window: 20
  success: terminated   # measure=success: terminated | return (env return >= success_return)
  success_return: null
