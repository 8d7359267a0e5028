# One-step actor-critic, linear over an order-3 Fourier basis: the paper's pinball learner.
defaults:
  - actor_critic_schema
  - _self_

name: actor_critic
lr: 0.01              # the paper's text, actor and critic (pinball uses the authors' 0.001: agent/pinball.yaml)
actor_lr: null        # null = lr
critic_lr: null       # null = lr
gamma: 0.99
order: 3              # Fourier order: 4^4 = 256 features over (x, y, xdot, ydot) scaled to [0, 1]
variant: paper        # paper: Q(s, a) critic by SARSA, actor gradient weighted by Q(s, a) | advantage: V critic, TD error
normalize_step: false # true: step sizes divided by ||phi(s)||_2 (the authors' code)
init: 0.0             # initial actor and critic weights
