# NRS: the naive potential, Phi(s) = eta on a subgoal state and 0 elsewhere (human series).
defaults:
  - shaping_schema
  - _self_

name: nrs
potential: naive
subgoals: human
eta: ${env.nrs_eta}
terminal_potential: zero
