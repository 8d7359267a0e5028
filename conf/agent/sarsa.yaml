# Tabular SARSA with a Boltzmann (softmax) policy: the paper's four-rooms learner.
defaults:
  - sarsa_schema
  - _self_

name: sarsa
lr: 0.01           # paper text (the authors' code: 0.25, see experiment=fourrooms_authors)
gamma: 0.99
temperature: 0.01  # softmax temperature; the paper does not state it, the authors' code used 0.01
target: sarsa      # sarsa: executed next action | expected | fresh (authors': a fresh sample)
init: 0.0
