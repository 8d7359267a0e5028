# Four-rooms (Sutton, Precup & Singh 1999); tabular SARSA. The values are those of the paper
# authors' code (takato86/subgoal-based-reward-shaping, fourroom/in/configs/*.ini), which produced
# the paper's table; the paper's text states others (experiment=paper_text_fourrooms), and with
# them the table is not reproduced (docs/results/fourrooms_paper).
#   python -m srs_torchrl.train env=fourrooms shaping=hsrs
defaults:
  - fourrooms_schema
  - _self_

name: fourrooms
layout: null            # path to a text map ('w' = wall); null = the paper's 13x13 map
start: 0                # state 0 = cell (1, 1)
goal: null              # null = last free cell: 103 = cell (11, 11)
slip: 0.0               # ConstFourrooms-v0: deterministic moves (the paper's text: "failed with probability 0.33")
slip_mode: sutton       # sutton: one of the other three actions | uniform_neighbour
goal_reward: 1.0
max_steps: 1000         # episode cap (a truncation: learners bootstrap through it)
episodes: 1000          # the paper's budget; the root `episodes` defaults to it (episodes=200 overrides)
eta: 0.1                # HSRS/RSRS eta: static_human.ini (the paper's text: grid 0.01, 0.1, 1, 10, 100 -> 0.01)
nrs_eta: 0.01           # NRS eta: naive_human.ini (the paper's text: 0.01)
achiever:
  kind: exact           # a subgoal is a cell: achieved on entering it
metrics:
  thresholds: [500, 300, 100, 50]  # the paper's time-to-threshold steps
  smoothing: 1          # no moving average in four-rooms
  asymptotic_window: 100  # last 100 episodes (the paper does not state its window)
  convention: ours      # headline scoring: ours | authors (lengths - 1 as their runner records, asymptote =
                        # last 10 episodes; same times to threshold); summary.json and the report carry both
