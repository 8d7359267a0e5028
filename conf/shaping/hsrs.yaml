# HSRS: subgoal-based reward shaping with the participants' series (Phi = eta * count;
# pickplace: Phi = eta * V(abstract state), V learned online, as in the paper).
#   python -m srs_torchrl.train shaping=hsrs [shaping.subgoals=path/to/my_subgoals.csv]
defaults:
  - shaping_schema
  - _self_

name: hsrs
potential: ${oc.select:env.srs_potential,counter}  # counter (Phi = eta * count); pickplace: learned (the paper)
subgoals: human            # the paper's 10 participant series (or a CSV path in the same schema)
eta: ${env.eta}
terminal_potential: zero   # zero (policy invariant) | authors (never zeroed)
