"""Learning throughput on pinball HSRS: srs_torchrl.train vs a one-run Python/numpy learner.

    python benchmarks/pinball_throughput.py [--seconds 20] [--envs 100 400] [--estimate-seconds 10]
                                            [--profile-envs 400] [--profile-seconds 10]
    python benchmarks/pinball_throughput.py --jobs [--job-runs 100] [--job-episodes 5]
                                            [--torch-episodes 1] [--processes 1 2]

``--jobs``: whole jobs of the real entry point instead (``python -m srs_torchrl.train env=pinball
shaping=hsrs runs=R episodes=E kernel=K`` in subprocesses under ``/usr/bin/time``: the episode
log, the progress bar, TensorBoard and checkpoints every 120 s all on), run to their end: for
``kernel=numba`` one job alone and then two at once (two processes, seeds 0 and 1: both cores,
as a 2-job joblib multirun runs them), and ``kernel=torch`` alone (``--torch-episodes``, a shorter
budget: the same batch, about 4 times slower). Each job's env steps/s, full-batch throughput and
tail ratio come from its ``summary.json``, its peak RSS from ``time``; the two-process line gives
the aggregate (both jobs' env steps over the wall time of the pair).

Prints JSON: env steps per second (including the actor-critic update) of the one-run loop of
``pinball_reference_loop.py`` (the way the paper's code ran) and of ``srs_torchrl`` at each
``--envs`` (``env=pinball shaping=hsrs runs=<n/10>``: 10 participant series x runs), measured
in this process one after the other, and the ratios. The srs_torchrl number times the engine
``python -m srs_torchrl.train env=pinball`` runs (the fused engine, numba physics) on a job
that does not finish within the time budget, the clock starting after its first step.

It also gives an ESTIMATE (not a measurement) of the wall time of the full pinball comparison
(``experiment=paper_pinball``: AC on 100 envs, HSRS / RSRS / NRS on 1000 envs each, 250
episodes, run one after the other), from the steps/s measured at those batch sizes and an
assumed mean episode length (see ``estimate`` in the output), and with ``--profile-envs`` a
breakdown of one srs_torchrl iteration (physics, shaping transforms, policy, update, rest of
the collector) by wrapping the pieces in timers.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

sys.path.insert(0, str(Path(__file__).parent))
from pinball_reference_loop import numpy_one_run  # noqa: E402
from timing import run_header, timed_run  # noqa: E402

from srs_torchrl.config import register_configs  # noqa: E402
from srs_torchrl.train import CONF_DIR  # noqa: E402
from srs_torchrl.training.builders import build_experiment  # noqa: E402
from srs_torchrl.training.runner import make_engine  # noqa: E402

EPISODES = 250
#: The paper's comparison: (method, shaping, runs per series or runs, envs).
COMPARISON = (("AC", "none", 100, 100), ("HSRS", "hsrs", 100, 1000), ("RSRS", "rsrs", 100, 1000),
              ("NRS", "nrs", 100, 1000))
#: Assumed mean episode length over the 250 episodes of a run (see the docstring of ``estimate``).
ASSUMED_MEAN_STEPS = 4500


class _Budget(Exception):
    pass


def _trainer(shaping: str, runs: int, engine: str = "fused"):
    """The engine ``python -m srs_torchrl.train env=pinball`` runs (``engine``: fused or collector)."""
    register_configs()
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=["env=pinball", f"shaping={shaping}", f"runs={runs}", "episodes=100000",
                                           "output_dir=/tmp/bench", "progress=false", "steps_per_batch=1",
                                           f"engine={engine}"])
    return make_engine(cfg, build_experiment(cfg))


def srs_torchrl_sps(n_envs: int, seconds: float, shaping: str = "hsrs") -> float:
    """Steps/s of ``python -m srs_torchrl.train env=pinball shaping=<shaping>`` with ``n_envs`` envs."""
    runs = n_envs if shaping == "none" else n_envs // 10  # shaped: 10 participant series x runs
    trainer = _trainer(shaping, runs)
    assert trainer.n_envs == n_envs, (trainer.n_envs, n_envs)
    return timed_run(trainer, seconds)


def profile_breakdown(n_envs: int, seconds: float) -> dict:
    """Milliseconds per collector iteration spent in each piece of an HSRS job with ``n_envs`` envs.

    Timers wrap (nested pieces are reported inside their parent): the whole env step of the
    collector (``TransformedEnv.step_and_maybe_reset``: base env + StepCounter + SubgoalShaping
    + RewardSum + partial resets), the base env's ``_step`` and its ``physics_step``, the
    shaping transform, the policy (Fourier features + softmax actor, called by the collector),
    the actor-critic update (``CollectorEngine._update``: loss, backward, SGD) and the episode
    log. "collector/trainer rest" is the iteration time not inside any of them (the
    Collector's own TensorDict work, the trainer's reshapes and bookkeeping).
    """
    trainer = _trainer("hsrs", n_envs // 10, engine="collector")  # the breakdown wraps the Collector path
    env = trainer.x.env
    base = env.base_env
    shaping = next(t for t in env.transform if type(t).__name__ == "SubgoalShaping")
    acc = defaultdict(float)
    counting = [False]

    def wrap(obj, name, label):
        fn = getattr(obj, name)

        def timed(*args, **kwargs):
            t = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                if counting[0]:
                    acc[label] += time.perf_counter() - t

        setattr(obj, name, timed)

    wrap(env, "step_and_maybe_reset", "env step (all)")
    wrap(base, "_step", "  base env _step")
    wrap(base, "physics_step", "    physics_step")
    wrap(shaping, "_step", "  SubgoalShaping._step")
    wrap(trainer.x.policy, "forward", "policy (features + actor)")
    wrap(trainer, "_update", "update (loss + backward + SGD)")
    wrap(trainer, "_log_episodes", "episode log")
    start = {}
    inner = trainer._log_episodes

    def clock(*args, **kwargs):
        inner(*args, **kwargs)
        now = time.perf_counter()
        if not start:
            start.update(t=now, it=trainer.stats.iterations)
            counting[0] = True
        elif now - start["t"] > seconds:
            start.update(end=now, it_end=trainer.stats.iterations)
            raise _Budget

    trainer._log_episodes = clock
    try:
        trainer.run()
    except _Budget:
        pass
    iters = start["it_end"] - start["it"]
    total = start["end"] - start["t"]
    ms = {k: 1e3 * v / iters for k, v in acc.items()}
    top = ms["env step (all)"] + ms["policy (features + actor)"] + ms["update (loss + backward + SGD)"] \
        + ms["episode log"]
    ms["collector/trainer rest"] = 1e3 * total / iters - top
    ms["iteration total"] = 1e3 * total / iters
    return {"envs": n_envs, "iterations": iters, "ms_per_iteration": {k: round(v, 3) for k, v in ms.items()},
            "note": "timer wrappers; indented entries are included in the entry above them"}


def estimate(sps: dict, mean_steps: float = ASSUMED_MEAN_STEPS) -> dict:
    """ESTIMATED wall time of the full comparison from measured steps/s.

    A job steps its whole batch until every run has 250 episodes, so it takes
    ``iterations = 250 * L`` collector iterations, with ``L`` the mean episode length of its
    slowest run, each costing ``N / sps(N)`` seconds: ``T_job = 250 * L * N / sps(N)``; the four
    jobs run one after the other. ``L`` is assumed: the paper's pinball curves start at the
    10000-step cap and reach a mean of ~3000-3600 steps over episodes 201-250 (asymptotic_steps in
    ``data/paper/results.csv``; the 3000-step level is reached after 15-52 episodes): about 7500
    steps over the first 50 episodes and ~3600 after gives ~4400, rounded to 4500. The slowest of
    1000 runs is longer than the mean run, so the ``L = 10000`` column (every episode of the
    slowest run at the cap) is the upper bound.
    """
    rows, total, upper = {}, 0.0, 0.0
    for method, shaping, runs, n in COMPARISON:
        key = f"{shaping}_{n}"
        t = EPISODES * mean_steps * n / sps[key]
        t_max = EPISODES * 10000 * n / sps[key]
        rows[method] = {"envs": n, "steps_per_s": round(sps[key], 1), "hours_at_assumed_L": round(t / 3600, 2),
                        "hours_at_cap_L_10000": round(t_max / 3600, 2)}
        total += t
        upper += t_max
    return {"ESTIMATE": "not measured: T = sum over the 4 jobs of 250 * L * N / sps(N)",
            "assumed_mean_episode_steps_L": mean_steps, "per_method": rows,
            "total_hours_at_assumed_L": round(total / 3600, 2),
            "total_hours_upper_bound_L_10000": round(upper / 3600, 2),
            "numpy_one_run_equivalent_hours": round(
                sum(EPISODES * mean_steps * n for _, _, _, n in COMPARISON) / sps["numpy_one_run"] / 3600, 1)}


def train_job(*overrides: str) -> subprocess.Popen:
    """Starts ``python -m srs_torchrl.train env=pinball shaping=hsrs *overrides`` under ``time``."""
    job = Path(tempfile.mkdtemp()) / "job"
    cmd = ["/usr/bin/time", "-f", "%e %M", sys.executable, "-W", "ignore", "-m", "srs_torchrl.train", "env=pinball",
           "shaping=hsrs", *overrides, f"hydra.run.dir={job}"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    p.job, p.cmd = job, " ".join(cmd[3:])
    return p


def job_result(p: subprocess.Popen) -> dict:
    _, err = p.communicate()
    if p.returncode != 0:
        raise RuntimeError(err[-3000:])
    wall, rss_kb = err.strip().splitlines()[-1].split()
    s = json.loads((p.job / "summary.json").read_text())
    shutil.rmtree(p.job.parent, ignore_errors=True)
    keys = ("engine", "env_steps", "wall_s", "steps_per_second", "full_batch_steps_per_second", "tail_ratio",
            "n_envs")
    return {**{k: s.get(k) for k in keys}, "process_wall_s": float(wall), "peak_rss_mb": round(int(rss_kb) / 1024, 1),
            "command": p.cmd}


def whole_jobs(args) -> dict:
    """The ``--jobs`` measurements (see the module docstring)."""
    out = {}
    common = [f"runs={args.job_runs}", "threads=1", *args.extra]
    if 1 in args.processes:
        out["numba_one_process"] = job_result(train_job(*common, f"episodes={args.job_episodes}", "kernel=numba"))
        print(json.dumps({"numba_one_process": out["numba_one_process"]}), flush=True)
    if 2 in args.processes:
        t0 = time.perf_counter()
        pair = [train_job(*common, f"episodes={args.job_episodes}", "kernel=numba", f"seed={seed}") for seed in (0, 1)]
        jobs = [job_result(p) for p in pair]
        wall = time.perf_counter() - t0
        out["numba_two_processes"] = {
            "jobs": jobs, "pair_wall_s": round(wall, 1),
            "aggregate_steps_per_second": sum(j["env_steps"] for j in jobs) / max(j["process_wall_s"] for j in jobs),
            "aggregate_engine_steps_per_second": sum(j["steps_per_second"] for j in jobs)}
        print(json.dumps({"numba_two_processes": out["numba_two_processes"]}), flush=True)
    if args.torch_episodes > 0:
        out["torch_one_process"] = job_result(train_job(*common, f"episodes={args.torch_episodes}", "kernel=torch"))
        print(json.dumps({"torch_one_process": out["torch_one_process"]}), flush=True)
    if "numba_one_process" in out and "torch_one_process" in out:
        out["numba_vs_torch"] = out["numba_one_process"]["steps_per_second"] / out["torch_one_process"]["steps_per_second"]
    return out


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--jobs", action="store_true", help="whole train jobs, kernel=numba vs kernel=torch (see above)")
    p.add_argument("--job-runs", type=int, default=100, help="--jobs: runs per series (envs = 10 x runs)")
    p.add_argument("--job-episodes", type=int, default=5, help="--jobs: the numba jobs' episode budget")
    p.add_argument("--torch-episodes", type=int, default=1, help="--jobs: the torch job's budget (0 skips it)")
    p.add_argument("--processes", type=int, nargs="+", default=[1, 2], help="--jobs: 1 (one job), 2 (two at once)")
    p.add_argument("--extra", nargs="*", default=[], help="--jobs: more overrides, e.g. experiment=pinball_authors")
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--envs", type=int, nargs="+", default=[100, 400])
    p.add_argument("--estimate-seconds", type=float, default=10.0,
                   help="seconds per extra measurement for the estimate (AC at 100 envs, HSRS at 1000); 0 skips")
    p.add_argument("--profile-envs", type=int, default=400, help="0 skips the breakdown")
    p.add_argument("--profile-seconds", type=float, default=10.0)
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    if args.jobs:
        out = {**run_header(), **whole_jobs(args), "loadavg_after": [round(x, 2) for x in os.getloadavg()]}
        print(json.dumps(out, indent=1))
        return
    out = {**run_header(), "seconds": args.seconds}
    t_all = time.perf_counter()
    out["numpy_one_run"] = numpy_one_run(args.seconds)
    sps = {"numpy_one_run": out["numpy_one_run"]}
    for n in args.envs:
        out[f"srs_torchrl_{n}"] = sps[f"hsrs_{n}"] = srs_torchrl_sps(n, args.seconds)
        out[f"ratio_vs_numpy_{n}"] = out[f"srs_torchrl_{n}"] / out["numpy_one_run"]
    if args.estimate_seconds > 0:
        for _, shaping, _, n in COMPARISON[:2]:  # RSRS and NRS do the same work per step as HSRS
            if f"{shaping}_{n}" not in sps:
                sps[f"{shaping}_{n}"] = srs_torchrl_sps(n, args.estimate_seconds, shaping)
        sps["rsrs_1000"] = sps["nrs_1000"] = sps["hsrs_1000"]
        out["estimate_sps_measured"] = {"none_100 (AC)": sps["none_100"], "hsrs_1000": sps["hsrs_1000"],
                                        "seconds": args.estimate_seconds,
                                        "rsrs_1000, nrs_1000": "taken equal to hsrs_1000 (same work per step)"}
        out["estimate_full_comparison"] = estimate(sps)
    if args.profile_envs:
        out["profile"] = profile_breakdown(args.profile_envs, args.profile_seconds)
    out["benchmark_wall_s"] = round(time.perf_counter() - t_all, 1)
    out["loadavg_after"] = [round(x, 2) for x in os.getloadavg()]
    out["goal_50x_at_400"] = (out["ratio_vs_numpy_400"] >= 50) if 400 in args.envs else None
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
