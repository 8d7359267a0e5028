env:
  name: gym
  id: MiniGrid-DoorKey-5x5-v0
  kwargs: {}
  imports:
  - minigrid
  wrappers:
  - minigrid.wrappers:ImgObsWrapper
  - gymnasium.wrappers:FlattenObservation
  num_envs: 8
  vector: sync
  max_steps: null
  obs_scale: 0.1
  runs: 10
  episodes: 400
  eta: 0.1
  nrs_eta: 0.1
  achiever:
    kind: box
    radius: null
    half_widths: null
    indices: null
  metrics:
    measure: success
    thresholds:
    - 0.5
    - 0.8
    - 0.9
    smoothing: 20
    asymptotic_window: 100
    success: terminated
    success_return: null
    convention: ours
agent:
  name: dqn
  gamma: 0.99
  lr: 0.0001
  hidden:
  - 64
  - 64
  double_dqn: true
  buffer_size: 100000
  batch_size: 64
  frames_per_batch: 64
  utd: 0.25
  init_random_frames: 1000
  eps_start: 1.0
  eps_end: 0.05
  annealing_frames: 20000
  target_update: hard
  target_interval: 249
  tau: 0.005
  max_grad_norm: 10.0
shaping:
  name: nrs
  potential: naive
  subgoals: srs_torchrl/data/doorkey/human_subgoals.yaml
  eta: 0.1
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
episodes: 400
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
output_dir: /work/jobs/dk_study/dqn_nrs
