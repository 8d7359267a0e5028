# @package _global_
# The paper's pick-and-place comparison: DDPG (+ HER), HSRS, RSRS and NRS as the authors ran them
# (env/pickplace.yaml, agent/pickplace.yaml: multi-goal, HER 'future' k 4, 6 workers, 200 epochs),
# the paper's runs (10) and eta (1), as one Hydra multirun:
#   python -m srs_torchrl.train experiment=paper_pickplace threads=8
#   python -m srs_torchrl.train experiment=paper_pickplace agent.her=none   # the same four without HER
#   python -m srs_torchrl.report outputs/multirun/<date>/<time>
# Each job is days of CPU on a small machine (docs/benchmarks_pickplace.md: the estimate); on a
# Slurm cluster, one job per node:
#   hydra/launcher=submitit_slurm hydra.launcher.partition=<partition> hydra.launcher.cpus_per_task=16 \
#   hydra.launcher.timeout_min=4320
defaults:
  - override /env: pickplace
  - override /agent: pickplace

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      shaping: none,hsrs,rsrs,nrs
