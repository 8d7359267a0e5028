# RSRS: the same shaping with random subgoal series (the paper's shipped random series;
# shaping.subgoals=generate draws fresh reachable ones from shaping.generate_seed).
defaults:
  - shaping_schema
  - _self_

name: rsrs
potential: counter
subgoals: random
eta: ${env.eta}
terminal_potential: zero
generate_series: 10
generate_length: 2
