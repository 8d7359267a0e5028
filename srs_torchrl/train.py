"""``python -m srs_torchrl.train [overrides]``: one training job from the Hydra config tree.

    python -m srs_torchrl.train                                  # the paper's four-rooms HSRS job
    python -m srs_torchrl.train shaping=none runs=10 episodes=200
    python -m srs_torchrl.train -m shaping=none,hsrs,rsrs,nrs    # the method comparison
    python -m srs_torchrl.train env=pickplace shaping=hsrs       # pick-and-place: DDPG, 10 runs x 200 epochs
"""
from __future__ import annotations

import logging
import sys

import hydra
from omegaconf import DictConfig

from srs_torchrl.config import register_configs
from srs_torchrl.training.checkpoint import Interrupted, NonFiniteError
from srs_torchrl.training.runner import run_job

log = logging.getLogger("srs_torchrl.train")
register_configs()
from srs_torchrl.config_dir import CONF_DIR  # noqa: E402  (the wheel's copy or the checkout's conf/)


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def main(cfg: DictConfig) -> float:
    try:
        summary = run_job(cfg)  # config -> job dir -> experiment -> engine -> episodes/epochs -> summary
    except (ValueError, NonFiniteError) as e:
        log.error("%s", e)
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    except Interrupted as e:
        log.warning("%s", e)
        print(f"interrupted: {e}", file=sys.stderr)
        e.pass_on()  # in a submitit job, SIGUSR2's own handler: it requeues the job (which then resumes)
        sys.exit(e.exit_code)  # 130 after Ctrl-C, 143 after SIGTERM
    # the job's asymptotic measure (steps, success_rate; a Gymnasium task's return or success)
    return next(v["mean"] for k, v in summary.items() if k.startswith("asymptotic_") and isinstance(v, dict))


run = run_job  # the job as a function: run(cfg) -> summary

if __name__ == "__main__":
    main()
