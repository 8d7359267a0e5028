achiever:
  kind: FlagAchiever
  indices: null
series:
- - - 0.0
  - - 1.0
  - - 2.0
