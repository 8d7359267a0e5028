# Pinball (Konidaris & Barto 2009) on the paper's "simple" map; actor-critic on a Fourier basis.
# The values are those of the paper authors' code (pinball/in/configs/*.json and its runner),
# which produced the paper's table; the paper's text states others (experiment=paper_text_pinball),
# whose learner diverges (docs/results/pinball_authors_1_10).
#   python -m srs_torchrl.train env=pinball shaping=hsrs
#   python -m srs_torchrl.train env=pinball env.map=hard shaping=none     # or env.map=path/to/my_map.cfg
defaults:
  - pinball_schema
  - _self_

name: pinball
map: simple             # simple (the paper's) | hard | medium | box | empty | a .cfg path in the usual format
noise: 0.1              # probability of executing a uniformly random action instead
reward_mode: goal_only  # goal_only: the authors' runner (only the +10000) | paper: the text's -1 no force, -5 force, +10000
backend: auto           # physics: auto (numba on CPU, torch on CUDA) | numba | torch (the same rules, to 1e-14)
max_steps: 10000        # episode cap (a truncation: learners bootstrap through it)
episodes: 250           # the paper's budget; the root `episodes` defaults to it (episodes=20 overrides)
eta: 1000.0             # HSRS/RSRS eta: static.json (the paper's text: grid 10, 100, 1000, 10000 -> 100)
nrs_eta: 100.0          # NRS eta: nrs.json (the paper's text: 100)
achiever:
  kind: radius          # a subgoal is a circle: achieved when the ball centre is strictly inside
  radius: null          # null = the subgoal file's radius column (0.04, the target's radius)
  indices: [0, 1]       # compare (x, y) only, at any velocity
metrics:
  thresholds: [3000, 2000, 1000, 500]  # the paper's time-to-threshold steps
  smoothing: 10         # after a 10-episode simple moving average
  asymptotic_window: 50 # last 50 episodes (201-250): the paper sees learning asymptotic by episode 200
  convention: ours      # headline scoring: ours | authors (rolling(10, min_periods=5), time = episode - 5,
                        # asymptote = episode 250: their analysis script); summary.json and the report carry both
