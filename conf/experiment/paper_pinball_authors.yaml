# @package _global_
# The paper's pinball comparison (AC, HSRS, RSRS, NRS) with the values of the authors' code
# (takato86/subgoal-based-reward-shaping, pinball/in/configs/{actor_critic,static,static_random,nrs}.json),
# which are the domain's defaults (conf/env/pinball.yaml, conf/agent/pinball.yaml: lr 0.001 with
# both step sizes divided by ||phi(s)||_2, rewards clipped to +10000 only, eta 1000 (HSRS, RSRS)
# and 100 (NRS)), as one multirun:
#   python -m srs_torchrl.train experiment=paper_pinball_authors
#   python -m srs_torchrl.train experiment=paper_pinball_authors runs=10   # 10 series x 10 runs
# Not taken: their never-zeroed terminal potential (shaping.terminal_potential=authors) and their
# 10000-step cap as a termination (ours truncates). The text's values: experiment=paper_pinball.
defaults:
  - override /env: pinball
  - override /agent: pinball
  - override /hydra/launcher: joblib

reproduces: authors

hydra:
  mode: MULTIRUN
  launcher:
    n_jobs: 2
  sweeper:
    params:
      shaping: none,hsrs,rsrs,nrs
