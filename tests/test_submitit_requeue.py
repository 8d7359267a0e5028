"""A submitit job that gets SIGUSR2 is requeued and resumes its own checkpoint.

SIGUSR2 is the signal submitit has Slurm send before the time limit (``--signal=USR2@<delay>``)
and at preemption. The job checkpoints after its current batch, then hands the signal to
submitit's own handler, which requeues the job with what Hydra's launcher's ``checkpoint``
returns: the same call, the same overrides. The requeued job finds its own directory holding an
unfinished job's checkpoint and resumes it (``resume=auto``, what a submitit job does when
``resume`` is not given); its outputs are those of an uninterrupted job. Through a real submitit
executor (``hydra/launcher=submitit_local``, whose controller restarts a task that asks to be
requeued), no mock.
"""
from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
from entrypoints import finished_job, start_module

pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
if not Path("/proc/self/cmdline").exists():  # the task's process is found by its command line
    pytest.skip("needs /proc", allow_module_level=True)

JOB = ["runs=1", "episodes=12", "env.max_steps=100", "progress=false", "logger=none", "engine=collector"]


def task_pids(sweep: Path) -> list[int]:
    """The submitit task processes of ``sweep`` (``python -m submitit.core._submit <sweep>/.submitit/...``)."""
    pids = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmd = (proc / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"submitit.core._submit" in cmd and any(str(sweep).encode() in part for part in cmd):
            pids.append(int(proc.name))
    return pids


def test_sigusr2_requeues_a_submitit_job_which_resumes_to_the_same_outputs(tmp_path_factory, tmp_path):
    reference = finished_job(tmp_path_factory, *JOB)
    sweep = tmp_path / "sweep"
    p = start_module("srs_torchrl.train", "-m", "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10",
                     *JOB, "checkpoint_interval_s=0.2", f"hydra.sweep.dir={sweep}")
    deadline = time.time() + 240
    while not list(sweep.glob("*/ckpt/last.pt")):
        assert p.poll() is None, p.communicate()[1][-3000:]
        assert time.time() < deadline, "no checkpoint within 240 s"
        time.sleep(0.05)
    (pid,) = task_pids(sweep)
    os.kill(pid, signal.SIGUSR2)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err[-3000:]
    (job,) = [s.parent for s in sweep.glob("*/summary.json")]
    assert (job / "episodes.csv").read_bytes() == (reference / "episodes.csv").read_bytes()
    logs = "".join(f.read_text() for f in (sweep / ".submitit").rglob("*_log.*"))
    assert "interrupted by SIGUSR2" in logs, logs[-3000:]  # the first run checkpointed and stopped
    assert "Requeued job" in logs and "resuming the job" in logs, logs[-3000:]  # submitit requeued it; it resumed
