"""Learning throughput on four-rooms HSRS: srs_torchrl.train vs a one-run numpy loop vs fused torch.

    python benchmarks/fourrooms_throughput.py [--seconds 20] [--envs 100 1000] [--steps-per-batch 1]

Prints env steps per second (including the SARSA update) of each, measured in one process one
after the other, and the ratios. The srs_torchrl number times ``OnlineTrainer`` (the Collector
loop of ``python -m srs_torchrl.train``) on a job that does not finish within the time
budget, after one warm-up batch.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

sys.path.insert(0, str(Path(__file__).parent))
from fourrooms_reference_loops import fused_torch, numpy_one_run  # noqa: E402
from timing import run_header, timed_run  # noqa: E402

from srs_torchrl.config import register_configs  # noqa: E402
from srs_torchrl.train import CONF_DIR  # noqa: E402
from srs_torchrl.training.builders import build_experiment  # noqa: E402
from srs_torchrl.training.online import OnlineTrainer  # noqa: E402


def srs_torchrl_sps(n_envs: int, seconds: float, steps_per_batch: int) -> float:
    register_configs()
    runs = n_envs // 10  # 10 participant series x runs
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[f"runs={runs}", "episodes=100000", "output_dir=/tmp/bench",
                                           "progress=false", f"steps_per_batch={steps_per_batch}"])
    return timed_run(OnlineTrainer(build_experiment(cfg), cfg.episodes, cfg.steps_per_batch), seconds)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--envs", type=int, nargs="+", default=[100, 1000])
    p.add_argument("--steps-per-batch", type=int, default=1)
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    out = {**run_header(), "seconds": args.seconds, "steps_per_batch": args.steps_per_batch}
    out["numpy_one_run"] = numpy_one_run(args.seconds)
    for n in args.envs:
        out[f"fused_torch_{n}"] = fused_torch(n, args.seconds)
        out[f"srs_torchrl_{n}"] = srs_torchrl_sps(n, args.seconds, args.steps_per_batch)
        out[f"ratio_vs_numpy_{n}"] = out[f"srs_torchrl_{n}"] / out["numpy_one_run"]
        out[f"ratio_vs_fused_{n}"] = out[f"srs_torchrl_{n}"] / out[f"fused_torch_{n}"]
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
