# @package _global_
# The paper's pick-and-place comparison: DDPG, HSRS, RSRS and NRS with the paper's runs (10),
# env workers (10 per run), epochs (200) and eta (1), as one Hydra multirun:
#   python -m srs_torchrl.train experiment=paper_pickplace threads=8
#   python -m srs_torchrl.report outputs/multirun/<date>/<time>
# Each job is hours of CPU (docs/benchmarks_pickplace.md); on a Slurm cluster add
#   hydra/launcher=submitit_slurm hydra.launcher.partition=<partition> hydra.launcher.timeout_min=1440
defaults:
  - override /env: pickplace
  - override /agent: pickplace

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      shaping: none,hsrs,rsrs,nrs
