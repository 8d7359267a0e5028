# RSRS: the same shaping with random subgoal series (the paper's shipped random series;
# shaping.subgoals=generate draws fresh reachable ones from shaping.generate_seed; pickplace:
# `random` is one fresh series per run, box targets drawn within the observation's range).
defaults:
  - shaping_schema
  - _self_

name: rsrs
potential: ${oc.select:env.srs_potential,counter}  # counter (Phi = eta * count); pickplace: learned (the paper)
subgoals: random
eta: ${env.eta}
terminal_potential: zero
generate_series: 10
generate_length: 2
