# The paper's learner for pinball (selected by env=pinball): the actor-critic of actor_critic.yaml,
# with the authors' code values (pinball/in/configs/actor_critic.json; the paper's text: lr 0.01,
# unnormalised, which diverges).
defaults:
  - actor_critic
  - _self_

lr: 0.001             # the authors' code (the paper's text: 0.01, experiment=paper_text_pinball)
normalize_step: true  # the authors' code: both step sizes divided by ||phi(s)||_2
