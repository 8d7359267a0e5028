# @package _global_
# The values of the paper authors' code for pinball (rather than the paper's text):
#   python -m srs_torchrl.train experiment=pinball_authors shaping=hsrs
# (their terminal potential was never zeroed either: add shaping.terminal_potential=authors
# for that too; their 10000-step cap was a termination, ours stays a truncation).
defaults:
  - override /env: pinball
  - override /agent: pinball

# the report shows the paper's numbers beside these runs, marked where eta differs
reproduces: authors
agent:
  lr: 0.001
  normalize_step: true  # both step sizes divided by ||phi(s)||_2
env:
  reward_mode: goal_only  # negative rewards clipped to 0: the learner sees only the +10000
  eta: 1000.0   # HSRS / RSRS
  nrs_eta: 100.0 # NRS
