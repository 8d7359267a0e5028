# @package _global_
# The values of the paper authors' code for pinball: since they became the domain's defaults
# (conf/env/pinball.yaml, conf/agent/pinball.yaml), this preset is `env=pinball` with the
# reproduction declared; kept so that earlier commands still run:
#   python -m srs_torchrl.train experiment=pinball_authors shaping=hsrs
# (their terminal potential was never zeroed either: add shaping.terminal_potential=authors
# for that too; their 10000-step cap was a termination, ours stays a truncation).
defaults:
  - override /env: pinball
  - override /agent: pinball

reproduces: authors
