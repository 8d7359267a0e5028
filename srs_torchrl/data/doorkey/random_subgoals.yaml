description: 'RSRS for MiniGrid-DoorKey-5x5-v0: 10 series of 3 random cells (seed
  0): srs_torchrl.envs.minigrid_predicates.random_doorkey_subgoals(n_series=10, length=3,
  seed=0)'
series:
- label: 0
  subgoals:
  - name: cell1_2_2
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 2
      y: 2
  - name: cell2_1_1
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 1
      y: 1
  - name: cell3_3_1
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 3
      y: 1
- label: 1
  subgoals:
  - name: cell1_3_2
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 3
      y: 2
  - name: cell2_1_3
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 1
      y: 3
  - name: cell3_2_2
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 2
      y: 2
- label: 2
  subgoals:
  - name: cell1_1_2
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 1
      y: 2
  - name: cell2_2_2
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 2
      y: 2
  - name: cell3_3_1
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 3
      y: 1
- label: 3
  subgoals:
  - name: cell1_2_2
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 2
      y: 2
  - name: cell2_1_1
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 1
      y: 1
  - name: cell3_2_1
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 2
      y: 1
- label: 4
  subgoals:
  - name: cell1_2_2
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 2
      y: 2
  - name: cell2_3_2
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 3
      y: 2
  - name: cell3_1_2
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 1
      y: 2
- label: 5
  subgoals:
  - name: cell1_1_2
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 1
      y: 2
  - name: cell2_1_1
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 1
      y: 1
  - name: cell3_3_1
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 3
      y: 1
- label: 6
  subgoals:
  - name: cell1_2_1
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 2
      y: 1
  - name: cell2_3_2
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 3
      y: 2
  - name: cell3_1_1
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 1
      y: 1
- label: 7
  subgoals:
  - name: cell1_1_1
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 1
      y: 1
  - name: cell2_1_3
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 1
      y: 3
  - name: cell3_2_1
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 2
      y: 1
- label: 8
  subgoals:
  - name: cell1_2_2
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 2
      y: 2
  - name: cell2_1_3
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 1
      y: 3
  - name: cell3_1_2
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 1
      y: 2
- label: 9
  subgoals:
  - name: cell1_2_1
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 2
      y: 1
  - name: cell2_1_1
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 1
      y: 1
  - name: cell3_3_1
    kind: predicate
    predicate: srs_torchrl.envs.minigrid_predicates:agent_at
    args:
      x: 3
      y: 1
