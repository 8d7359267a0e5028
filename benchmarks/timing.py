"""Timing a real training engine for a fixed wall-clock budget (shared by the benchmarks)."""
from __future__ import annotations

import os
import platform
import sys
import time


class _Budget(Exception):
    pass


def timed_run(trainer, seconds: float) -> float:
    """Env steps/s of ``trainer.run()`` from the end of its first iteration until ``seconds`` later.

    The clock hooks the engine's ``_iterate`` (one batched step and its update), so it measures
    whole iterations and nothing of the set-up.
    """
    start = {}
    iterate = trainer._iterate

    def timed():
        done = iterate()
        now = time.perf_counter()
        if not start:
            start.update(t=now, steps=trainer.stats.env_steps)
        elif now - start["t"] > seconds:
            start.update(end=now, end_steps=trainer.stats.env_steps)
            raise _Budget
        return done

    trainer._iterate = timed
    try:
        trainer.run()
    except _Budget:
        pass
    return (start["end_steps"] - start["steps"]) / (start["end"] - start["t"])


def run_header() -> dict:
    """What every benchmark's JSON starts with: machine, date, the command line, load before."""
    import torch

    return {"machine": f"{platform.node()} {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
                       f"{torch.get_num_threads()} torch thread(s), torch {torch.__version__}, "
                       f"python {platform.python_version()}",
            "date": time.strftime("%Y-%m-%d %H:%M"), "command": " ".join(["python", *sys.argv]),
            "loadavg_before": [round(x, 2) for x in os.getloadavg()]}
