source: /work/frozen_sac/srs_torchrl/data/mountaincar/human_subgoals.yaml
achiever:
  kind: RegionAchiever
  indices:
  - 0
  radius:
  - - 1.0
    - 1.0
series:
- - - -1.0499999523162842
  - - 0.3499999940395355
names:
- - left_hill
  - right_slope
