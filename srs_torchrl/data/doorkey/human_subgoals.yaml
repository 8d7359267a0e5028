# HSRS for MiniGrid DoorKey (any size): the human-obvious series, as predicates over the env's state.
#   SubgoalShapingWrapper.from_file(gym.make("MiniGrid-DoorKey-5x5-v0"), path, CounterPotential(0.1), gamma=0.99)
description: "DoorKey: pick up the key, open the door, reach the goal"
series:
  - label: 0
    subgoals:
      - {name: key, kind: predicate, predicate: "srs_torchrl.envs.minigrid_predicates:has_key"}
      - {name: door, kind: predicate, predicate: "srs_torchrl.envs.minigrid_predicates:door_open"}
      - {name: goal, kind: predicate, predicate: "srs_torchrl.envs.minigrid_predicates:at_goal"}
