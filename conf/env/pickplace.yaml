# Pick-and-place: gymnasium-robotics FetchPickAndPlace-v4 made single-goal (the goal and the
# object's start fixed within a run, drawn from the run's seed), DDPG (agent/ddpg.yaml).
#   python -m srs_torchrl.train env=pickplace shaping=hsrs          # the paper's job: 10 runs x 200 epochs
#   python -m srs_torchrl.train -m env=pickplace shaping=none,hsrs,rsrs,nrs
#   python -m srs_torchrl.train env=pickplace runs=2 epochs=20 env.workers=2 env.parallel=false   # a laptop
defaults:
  - pickplace_schema
  - _self_

name: pickplace
gym_id: FetchPickAndPlace-v4  # the gymnasium-robotics task (the paper: OpenAI Gym's FetchPickAndPlace)
runs: 10                # "the learning repeated 10 times"; the root `runs` defaults to it (runs=2 overrides)
workers: 10             # env workers per run ("ten workers stored episodes and calculated the gradient")
parallel: true          # true: ParallelEnv, one process per env | false: SerialEnv in this process
mp_start_method: null   # ParallelEnv's start method: null = torchrl's default (spawn) | fork | forkserver
max_steps: 50           # 50-step episodes, a truncation (the task never terminates)
epochs: 200             # the paper's budget; the root `epochs` defaults to it (epochs=20 overrides)
fix_goal: true          # single goal: one goal per run ...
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
