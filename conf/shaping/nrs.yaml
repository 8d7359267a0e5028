# NRS: the naive potential, Phi(s) = eta on a subgoal state and 0 elsewhere (human series).
defaults:
  - shaping_schema
  - _self_

name: nrs
potential: naive
subgoals: human
eta: ${env.nrs_eta}
terminal_potential: zero
variant: paper             # paper: Phi(s) = eta on subgoal states | authors: eta on the step a subgoal is achieved (their shaper's NaiveSRS)
                           # | entry_bonus: NOT potential based, eta on every entry into a subgoal state (a hypothesis test)
