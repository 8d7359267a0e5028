# HSRS for MountainCar (MountainCar-v0 and MountainCarContinuous-v0: observation [position, velocity]):
# the human-obvious series "swing back up the left hill, then climb the right slope" (the flag at
# position 0.45 ends the episode). Regions of the position alone (index 0), in the env's units.
#   python -m srs_torchrl.train env=mountaincar_continuous shaping=hsrs shaping.subgoals=srs_torchrl/data/mountaincar/human_subgoals.yaml
description: "MountainCar: back up the left hill, then up the right slope"
series:
  - label: 0
    subgoals:
      - {name: left_hill, kind: box, indices: [0], low: [-1.2], high: [-0.9]}
      - {name: right_slope, kind: box, indices: [0], low: [0.1], high: [0.6]}
