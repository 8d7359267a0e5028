# Pick-and-place as the authors' code ran it (their Baselines fork, her_rs): gymnasium-robotics
# FetchPickAndPlace-v4, multi-goal (a new goal and object start every episode, the goal observed),
# DDPG with hindsight replay (agent/pickplace.yaml), 6 workers, 200 epochs.
#   python -m srs_torchrl.train env=pickplace shaping=hsrs          # the authors' job: 10 runs x 200 epochs
#   python -m srs_torchrl.train -m env=pickplace shaping=none,hsrs,rsrs,nrs
#   python -m srs_torchrl.train env=pickplace runs=2 epochs=20 env.workers=2 env.parallel=false agent.batch_size=256
#   python -m srs_torchrl.train experiment=pickplace_single_goal    # the paper's text: single goal, no HER
# Epochs: Baselines' her learn() runs total_timesteps // n_cycles // T // rollout_batch_size epochs,
# with rollout_batch_size = env.num_envs = 1 per MPI worker (baselines.run: num_env or 1):
# 5e5 // 50 // 50 // 1 = 200 epochs on each of the 6 workers (3 M env steps in all).
defaults:
  - pickplace_schema
  - _self_

name: pickplace
gym_id: FetchPickAndPlace-v4  # the gymnasium-robotics task (the authors: gym's FetchPickAndPlace-v1)
goal: multi             # multi: the env's own goal every episode, observed (authors' code) | single: the paper's text
runs: 10                # "the learning repeated 10 times"; the root `runs` defaults to it (runs=2 overrides)
workers: 6              # env workers per run: the authors' `mpiexec -n 6` (one env each); the paper's text says ten
parallel: true          # true: ParallelEnv, one process per env | false: FetchBatchEnv, all envs in this process
mp_start_method: null   # ParallelEnv's start method: null = torchrl's default (spawn) | fork | forkserver
serial_env: false       # parallel=false: TorchRL's SerialEnv of GymEnv copies instead of FetchBatchEnv (the same data, slower)
max_steps: 50           # 50-step episodes, a truncation (the task never terminates)
epochs: 200             # the authors' --num_timesteps=5e5 (see above) and the paper's budget
fix_goal: true          # goal=single: one goal per run ...
fix_object: true        # ... and one object start per run
eta: 1.0                # HSRS/RSRS eta (paper: 1)
nrs_eta: 1.0            # NRS eta (paper: 1)
srs_potential: learned  # the potential of hsrs/rsrs here: a value over abstract states learned online (paper)
subgoal_margin: null    # null: the subgoal file's half-widths (authors' code) | 0.01: the paper's text, +-0.01
range_episodes: 20      # random-action episodes that measure the observation's range (RSRS targets)
metrics:
  thresholds: [0.2, 0.4, 0.6, 0.8]  # time to threshold: first epoch with test success rate >= threshold
  smoothing: 1
  asymptotic_window: 11  # mean test success rate over epochs 190-200 (the paper's asymptotic performance)
