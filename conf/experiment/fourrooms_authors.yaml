# @package _global_
# The values of the paper authors' code for four-rooms (rather than the paper's text):
#   python -m srs_torchrl.train experiment=fourrooms_authors shaping=hsrs
defaults:
  - override /env: fourrooms
  - override /agent: fourrooms

# the report shows the paper's numbers beside these runs, marked where eta differs
reproduces: authors
agent:
  lr: 0.25
  temperature: 0.01
env:
  eta: 0.1      # HSRS / RSRS
  nrs_eta: 0.01 # NRS
