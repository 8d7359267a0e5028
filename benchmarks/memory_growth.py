"""Memory of a long job: RSS growth after the first 1000 iterations (issue: the main job runs out of memory).

    python benchmarks/memory_growth.py fourrooms [--runs 100] [--iterations 50000] [--engine fused]
    python benchmarks/memory_growth.py pickplace [--cycles 40] [--diagnose] [agent.buffer_size=2000 ...]

Runs the job's real engine in this process (four-rooms: the default fused engine or
``--engine collector``, with the TensorBoard logger and checkpoints on; pick-and-place: the DDPG
epochs trainer) and samples the process's RSS (``/proc/self/statm``) every 100 iterations
(pick-and-place: every cycle). Prints JSON: RSS after the warm-up, at the end, the growth, and
the peak (``ru_maxrss``). Extra arguments are Hydra overrides of the job (pick-and-place).
``--diagnose`` (pick-and-place) also records, every cycle, the replay buffer's length, the gc's
live objects and live torch tensors, and diffs two ``tracemalloc`` snapshots (after warm-up and
at the end) by line: what Python-level allocation grows between them.
"""
from __future__ import annotations

import argparse
import gc
import json
import os
import resource
import sys
import tempfile
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

sys.path.insert(0, str(Path(__file__).parent))
from timing import run_header  # noqa: E402

from srs_torchrl.config import register_configs  # noqa: E402
from srs_torchrl.config_dir import CONF_DIR  # noqa: E402
from srs_torchrl.training.builders import build_experiment  # noqa: E402
from srs_torchrl.training.checkpoint import Checkpointer  # noqa: E402

PAGE_MB = os.sysconf("SC_PAGE_SIZE") / 2**20


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * PAGE_MB


class _Stop(Exception):
    pass


def compose_cfg(*overrides):
    register_configs()
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        return compose("config", overrides=list(overrides))


def fourrooms(args) -> dict:
    from srs_torchrl.training.runner import make_engine, make_logger

    tmp = Path(tempfile.mkdtemp())
    # The paper's budget (1000 episodes): runs do not finish within 50k iterations of the paper's text.
    cfg = compose_cfg(f"runs={args.runs}", "episodes=1000", f"output_dir={tmp}", "progress=false",
                      f"engine={args.engine}")
    torch.manual_seed(0)
    engine = make_engine(cfg, build_experiment(cfg), make_logger(cfg, tmp))
    samples = []
    step = engine._iterate

    def sampled():
        done = step()
        if engine.stats.iterations % 100 == 0:
            samples.append((engine.stats.iterations, rss_mb()))
            if engine.stats.iterations >= args.iterations:
                raise _Stop
        return done

    engine._iterate = sampled
    try:
        engine.run(Checkpointer(tmp, 5.0))
    except _Stop:
        pass
    return {"job": f"four-rooms {engine.n_envs} envs, {type(engine).__name__}", "samples": samples}


def pickplace(args) -> dict:
    from srs_torchrl.training.offpolicy import OffPolicyTrainer

    tmp = Path(tempfile.mkdtemp())
    cfg = compose_cfg("env=pickplace", "shaping=hsrs", f"runs={args.runs}", "epochs=1000", f"output_dir={tmp}",
                      "progress=false", "env.workers=2", "env.parallel=false", "agent.test_rollouts=2",
                      "agent.cycles=10",  # 10 cycles an epoch: the epoch ends (tests, the epoch log) recur too
                      # the job measured first (issue 16): single goal, no HER, Baselines' 2 rollouts of 256
                      "env.goal=single", "agent.her=none", "agent.rollouts_per_cycle=2", "agent.batch_size=256",
                      "agent.buffer_size=1000000", *args.overrides)
    torch.manual_seed(0)
    x = build_experiment(cfg)
    ag = cfg.agent
    trainer = OffPolicyTrainer(x, cfg.epochs, ag.cycles, ag.rollouts_per_cycle, ag.batches, ag.test_rollouts)
    samples, diag, snaps = [], [], {}
    learn = trainer._learn
    warmup = 10
    if args.diagnose:
        import tracemalloc

        tracemalloc.start(8)

    def sampled():  # the trainer learns once per cycle (its agent.batches gradient steps)
        out = learn()
        samples.append((len(samples) + 1, rss_mb()))
        if args.diagnose:
            gc.collect()
            objs = gc.get_objects()
            tensors = sum(1 for o in objs if isinstance(o, torch.Tensor))
            diag.append((len(samples), len(x.buffer), len(objs), tensors))
            if len(samples) in (warmup, args.cycles):
                snaps[len(samples)] = tracemalloc.take_snapshot()
        if len(samples) >= args.cycles:
            raise _Stop
        return out

    trainer._learn = sampled
    try:
        trainer.run(Checkpointer(tmp, 30.0))
    except _Stop:
        pass
    finally:
        x.env.close()
    # what the replay memory legitimately grows by: the bytes of the transitions stored after the
    # warm-up, until the buffer is full (LazyTensorStorage allocates its capacity untouched)
    buffers = getattr(x.buffer, "buffers", [x.buffer])
    per_slot = sum(v.element_size() * v[0].numel() for v in buffers[0].storage[0:1].values(True, True))
    per_cycle = ag.rollouts_per_cycle * x.workers * x.max_steps  # transitions per run and cycle
    runs_per_storage = x.runs if len(buffers) == 1 else 1
    capacity = len(buffers) * buffers[0].storage.max_size * runs_per_storage  # transitions, all runs
    warm_n = min(10 * per_cycle * x.runs, capacity)
    end_n = min(len(samples) * per_cycle * x.runs, capacity)
    replay = {"replay_bytes_per_transition": per_slot // runs_per_storage,
              "replay_transitions_stored": end_n, "replay_capacity_transitions": capacity,
              "replay_growth_after_warmup_mb": round((end_n - warm_n) * per_slot / runs_per_storage / 2**20, 1)}
    out = {**replay, "job": f"pick-and-place {x.runs} runs x {x.workers} workers, cycles of {ag.batches} batches, "
                  f"buffer {ag.buffer_size} slots" + (f", overrides {args.overrides}" if args.overrides else ""),
           "samples": samples}
    if args.diagnose:
        # (cycle, replay transitions per run, gc objects, torch tensors), every tenth cycle
        out["buffer_objects_tensors"] = diag[:: max(1, len(diag) // 10)] + [diag[-1]]
        if warmup in snaps and args.cycles in snaps:
            top = snaps[args.cycles].compare_to(snaps[warmup], "lineno")[:8]
            out["tracemalloc_growth_top"] = [f"{d.size_diff / 2**20:+.3f} MB {d.count_diff:+d} blocks "
                                             f"{d.traceback[0].filename}:{d.traceback[0].lineno}" for d in top]
    return out


def main():
    p = argparse.ArgumentParser()
    p.add_argument("domain", choices=["fourrooms", "pickplace"])
    p.add_argument("--runs", type=int, default=None)
    p.add_argument("--iterations", type=int, default=50000)
    p.add_argument("--engine", default="fused")
    p.add_argument("--cycles", type=int, default=40)
    p.add_argument("--diagnose", action="store_true", help="pickplace: buffer, gc and tensor counts, tracemalloc")
    p.add_argument("overrides", nargs="*", help="pickplace: Hydra overrides of the job, e.g. agent.buffer_size=2000")
    args = p.parse_intermixed_args()
    torch.set_num_threads(1)
    if args.runs is None:
        args.runs = 100 if args.domain == "fourrooms" else 2
    out = {**run_header(), **(fourrooms(args) if args.domain == "fourrooms" else pickplace(args))}
    s = out.pop("samples")
    warm = next((r for i, r in s if i >= (1000 if args.domain == "fourrooms" else 10)), s[0][1])
    out.update(rss_after_warmup_mb=round(warm, 1), rss_end_mb=round(s[-1][1], 1),
               growth_after_warmup_mb=round(s[-1][1] - warm, 1), iterations=s[-1][0],
               peak_rss_mb=round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
               rss_every_tenth=[(i, round(r, 1)) for i, r in s[:: max(1, len(s) // 10)]])
    print(json.dumps(out, indent=1), flush=True)  # the env teardown may end the process abruptly


if __name__ == "__main__":
    main()
