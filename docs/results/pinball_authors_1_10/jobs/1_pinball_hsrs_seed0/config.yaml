env:
  name: pinball
  map: simple
  noise: 0.1
  reward_mode: goal_only
  backend: auto
  max_steps: 10000
  episodes: 250
  eta: 1000.0
  nrs_eta: 100.0
  achiever:
    kind: radius
    radius: null
    half_widths: null
    indices:
    - 0
    - 1
  metrics:
    thresholds:
    - 3000.0
    - 2000.0
    - 1000.0
    - 500.0
    smoothing: 10
    asymptotic_window: 50
agent:
  name: actor_critic
  lr: 0.001
  actor_lr: null
  critic_lr: null
  gamma: 0.99
  order: 3
  variant: paper
  normalize_step: true
  init: 0.0
shaping:
  name: hsrs
  potential: counter
  subgoals: human
  eta: 1000.0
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
episodes: 250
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
output_dir: /work/jobs/r22/p10_hsrs
