# @package _global_
# The values of the paper authors' code for four-rooms: since they became the domain's defaults
# (conf/env/fourrooms.yaml, conf/agent/fourrooms.yaml), this preset is `env=fourrooms` with the
# reproduction declared; kept so that earlier commands still run:
#   python -m srs_torchrl.train experiment=fourrooms_authors shaping=hsrs
# (Until 2026-12-17 it left the slip at the text's 0.33; the reproducing runs used 0.)
defaults:
  - override /env: fourrooms
  - override /agent: fourrooms

reproduces: authors
