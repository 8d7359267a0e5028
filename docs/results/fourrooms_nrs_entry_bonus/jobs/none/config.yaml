env:
  name: fourrooms
  layout: null
  start: 0
  goal: null
  slip: 0.0
  slip_mode: sutton
  goal_reward: 1.0
  max_steps: 1000
  episodes: 1000
  eta: 0.1
  nrs_eta: 0.01
  achiever:
    kind: exact
    radius: null
    half_widths: null
    indices: null
  metrics:
    thresholds:
    - 500.0
    - 300.0
    - 100.0
    - 50.0
    smoothing: 1
    asymptotic_window: 100
    convention: ours
agent:
  name: sarsa
  lr: 0.25
  gamma: 0.99
  temperature: 0.01
  target: sarsa
  init: 0.0
shaping:
  name: none
  potential: none
  subgoals: human
  eta: 0.0
  terminal_potential: zero
  generate_series: 10
  generate_length: 2
  generate_seed: null
  learned_lr: 0.1
  learned_init: 0.0
  variant: paper
logger:
  name: tensorboard
  log_interval: 50
runs: 10
episodes: 1000
epochs: null
seed: 0
device: cpu
threads: 1
steps_per_batch: 1
engine: auto
kernel: auto
compile: false
progress: true
checkpoint_interval_s: 120.0
resume: null
reproduces: authors
output_dir: /work/jobs/r22/fr10_none
