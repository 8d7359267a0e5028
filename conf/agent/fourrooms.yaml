# The paper's learner for four-rooms (selected by env=fourrooms): tabular SARSA as in sarsa.yaml,
# with the authors' code values (fourroom/in/configs/sarsa.ini; the paper's text: lr 0.01).
defaults:
  - sarsa
  - _self_

lr: 0.25           # the authors' code (the paper's text: 0.01, experiment=paper_text_fourrooms)
temperature: 0.01  # the authors' code (the paper does not state it)
