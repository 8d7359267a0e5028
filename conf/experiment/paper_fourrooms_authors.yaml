# @package _global_
# The paper's four-rooms comparison with the values of the authors' code (takato86/
# subgoal-based-reward-shaping, fourroom/in/configs/{sarsa,static_human,static_random,naive_human}.ini)
# where they differ from the paper's text; everything else as experiment=paper_fourrooms:
#   python -m srs_torchrl.train experiment=paper_fourrooms_authors
#   python -m srs_torchrl.report outputs/multirun/<date>/<time>
# Not taken from their code: their NRS potential (shaping.variant=authors, a separate job),
# their never-zeroed terminal potential (shaping.terminal_potential=authors) and their
# duplicated policy seeds (every run here has its own).
defaults:
  - override /env: fourrooms
  - override /agent: fourrooms
  - override /hydra/launcher: joblib

reproduces: authors   # the report shows the paper's numbers beside these jobs, marked where eta differs
agent:
  lr: 0.25            # lr = 0.25 (the paper's text: 0.01)
  temperature: 0.01   # temperature = 1e-2 (the paper does not state it)
env:
  slip: 0.0           # env_id = ConstFourrooms-v0: deterministic moves (the paper's text: 0.33)
  eta: 0.1            # static_human.ini / static_random.ini: eta = 0.1 (the paper's text: 0.01)
  nrs_eta: 0.01       # naive_human.ini: eta = 0.01

hydra:
  mode: MULTIRUN
  launcher:
    n_jobs: 2
  sweeper:
    params:
      shaping: none,hsrs,rsrs,nrs
