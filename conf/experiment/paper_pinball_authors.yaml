# @package _global_
# The paper's pinball comparison (AC, HSRS, RSRS, NRS) with the values of the authors' code
# (takato86/subgoal-based-reward-shaping, pinball/in/configs/{actor_critic,static,static_random,nrs}.json,
# as read by experiment=pinball_authors) where they differ from the text:
#   python -m srs_torchrl.train experiment=paper_pinball_authors
#   python -m srs_torchrl.train experiment=paper_pinball_authors runs=10   # 10 series x 10 runs
# lr 0.001 with both step sizes divided by ||phi(s)||_2, rewards clipped to +10000 only (their
# runner), eta 1000 (HSRS, RSRS) and 100 (NRS). Not taken: their never-zeroed terminal potential
# (shaping.terminal_potential=authors) and their 10000-step cap as a termination (ours truncates).
defaults:
  - override /env: pinball
  - override /agent: pinball
  - override /hydra/launcher: joblib

reproduces: authors
agent:
  lr: 0.001
  normalize_step: true
env:
  reward_mode: goal_only
  eta: 1000.0
  nrs_eta: 100.0

hydra:
  mode: MULTIRUN
  launcher:
    n_jobs: 2
  sweeper:
    params:
      shaping: none,hsrs,rsrs,nrs
