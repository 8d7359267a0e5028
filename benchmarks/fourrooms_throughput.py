"""Four-rooms HSRS learning throughput of ``python -m srs_torchrl.train`` against references, in one run.

    python benchmarks/fourrooms_throughput.py [--runs 1 10 100] [--seconds 15] [--episodes 1000]

For each ``runs`` (x 10 participant series = envs), a whole job of the real entry point
(``python -m srs_torchrl.train runs=R episodes=E`` in a subprocess: the default fused engine,
the episode log, the progress bar, TensorBoard and checkpoints every 120 s all on) is run to its
end; its env steps per second, its full-batch throughput and its tail ratio come from its
``summary.json``. In the same benchmark run, one after the other: the one-run numpy loop (the
way the paper's code ran) and the compiled fused torch loop (no framework at all) at the same
number of envs. Prints JSON with the ratios the speed issue asks for.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).parent))
from fourrooms_reference_loops import fused_torch_compiled, numpy_one_run  # noqa: E402
from timing import run_header  # noqa: E402


def train_job(runs: int, episodes: int, *extra: str) -> dict:
    """A whole ``python -m srs_torchrl.train`` job; its summary plus the process's wall and peak RSS."""
    with tempfile.TemporaryDirectory() as tmp:
        job = Path(tmp) / "job"
        cmd = ["/usr/bin/time", "-f", "%e %M", sys.executable, "-W", "ignore", "-m", "srs_torchrl.train",
               f"runs={runs}", f"episodes={episodes}", f"hydra.run.dir={job}", *extra]
        t0 = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(r.stderr[-3000:])
        wall, rss_kb = r.stderr.strip().splitlines()[-1].split()
        s = json.loads((job / "summary.json").read_text())
    keys = ("engine", "env_steps", "wall_s", "steps_per_second", "full_batch_steps_per_second", "tail_ratio")
    return {**{k: s.get(k) for k in keys}, "process_wall_s": float(wall), "peak_rss_mb": int(rss_kb) / 1024,
            "timed_wall_s": time.perf_counter() - t0, "command": " ".join(cmd[3:])}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--runs", type=int, nargs="+", default=[1, 10, 100], help="runs per series (envs = 10 x runs)")
    p.add_argument("--episodes", type=int, default=1000)
    p.add_argument("--seconds", type=float, default=15.0, help="time of each reference loop")
    p.add_argument("--extra", nargs="*", default=[], help="more overrides for the jobs, e.g. compile=true")
    args = p.parse_args()
    torch.set_num_threads(1)
    out = {**run_header(), "episodes": args.episodes}
    out["numpy_one_run"] = numpy_one_run(args.seconds)
    for runs in args.runs:
        n = 10 * runs
        job = train_job(runs, args.episodes, *args.extra)
        ref = fused_torch_compiled(n, args.seconds)
        out[f"envs_{n}"] = {"srs_torchrl_job": job, "fused_compiled_reference": ref,
                            "ratio_vs_reference": job["steps_per_second"] / ref,
                            "ratio_vs_numpy_one_run": job["steps_per_second"] / out["numpy_one_run"]}
        print(json.dumps({f"envs_{n}": out[f"envs_{n}"]}), flush=True)
    out["loadavg_after"] = [round(x, 2) for x in __import__("os").getloadavg()]
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
