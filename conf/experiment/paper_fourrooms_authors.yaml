# @package _global_
# The paper's four-rooms comparison (SARSA, HSRS, RSRS, NRS) with the values of the authors' code
# (takato86/subgoal-based-reward-shaping, fourroom/in/configs/{sarsa,static_human,static_random,naive_human}.ini),
# which are the domain's defaults (conf/env/fourrooms.yaml: slip 0 as their ConstFourrooms-v0,
# eta 0.1, NRS eta 0.01; conf/agent/fourrooms.yaml: lr 0.25, temperature 0.01), as one multirun:
#   python -m srs_torchrl.train experiment=paper_fourrooms_authors
#   python -m srs_torchrl.report outputs/multirun/<date>/<time>
# Not taken from their code: their NRS potential (shaping.variant=authors, a separate job),
# their never-zeroed terminal potential (shaping.terminal_potential=authors) and their
# duplicated policy seeds (every run here has its own). The text's values: experiment=paper_fourrooms.
defaults:
  - override /env: fourrooms
  - override /agent: fourrooms
  - override /hydra/launcher: joblib

reproduces: authors   # the report shows the paper's numbers beside these jobs, marked where eta differs

hydra:
  mode: MULTIRUN
  launcher:
    n_jobs: 2
  sweeper:
    params:
      shaping: none,hsrs,rsrs,nrs
