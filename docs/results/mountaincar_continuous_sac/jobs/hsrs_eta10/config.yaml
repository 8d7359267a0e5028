env:
  name: gym
  id: MountainCarContinuous-v0
  kwargs: {}
  imports: []
  wrappers: []
  num_envs: 1
  vector: sync
  max_steps: null
  obs_scale: null
  runs: 5
  episodes: 50
  eta: 1.0
  nrs_eta: 1.0
  subgoal_files:
    human: data/mountaincar/human_subgoals.yaml
  achiever:
    kind: box
    radius: null
    half_widths: null
    indices: null
  metrics:
    measure: success
    thresholds:
    - 0.5
    - 0.9
    smoothing: 5
    asymptotic_window: 10
    success: terminated
    success_return: null
    convention: ours
agent:
  name: sac
  gamma: 0.9999
  lr: 0.0003
  hidden:
  - 64
  - 64
  buffer_size: 50000
  batch_size: 512
  frames_per_batch: 32
  utd: 1.0
  init_random_frames: 0
  polyak: 0.99
  alpha_init: 0.1
  num_qvalue_nets: 2
  max_grad_norm: null
shaping:
  name: hsrs
  potential: counter
  subgoals: human
  eta: 10.0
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
runs: 3
episodes: 40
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
output_dir: /work/jobs/sac_mcc/hsrs_eta10
