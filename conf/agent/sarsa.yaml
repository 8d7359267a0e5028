# Tabular SARSA with a Boltzmann (softmax) policy: the paper's four-rooms learner.
defaults:
  - sarsa_schema
  - _self_

name: sarsa
lr: 0.01           # the paper's text (four-rooms uses the authors' 0.25: agent/fourrooms.yaml)
gamma: 0.99
temperature: 0.01  # softmax temperature; the paper does not state it, the authors' code used 0.01
target: sarsa      # sarsa: executed next action | expected | fresh (authors': a fresh sample)
init: 0.0
