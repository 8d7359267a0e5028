# @package _global_
# The paper's pinball comparison: the base actor-critic (AC), HSRS, RSRS and NRS with the
# paper's runs (100 per series), episodes (250) and eta (100), as one Hydra multirun:
#   python -m srs_torchrl.train experiment=paper_pinball
#   python -m srs_torchrl.report outputs/multirun/<date>/<time>
#   python -m srs_torchrl.train experiment=paper_pinball runs=10   # 10 series x 10 runs (1/10 scale)
# The authors' code values instead: experiment=paper_pinball_authors.
defaults:
  - paper_text_pinball    # the text's values (lr, eta, slip / reward, normalisation)
  - override /env: pinball
  - override /agent: pinball
  - override /hydra/launcher: joblib


hydra:
  mode: MULTIRUN
  launcher:
    n_jobs: 2
  sweeper:
    params:
      shaping: none,hsrs,rsrs,nrs
