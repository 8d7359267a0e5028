"""Running the package's command-line entry points from tests, in fresh interpreters."""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path


def module_cmd(module: str, *args: str) -> list[str]:
    return [sys.executable, "-W", "ignore", "-m", module, *args]


def run_module(module: str, *args: str, timeout: float = 600, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(module_cmd(module, *args), capture_output=True, text=True, timeout=timeout, **kwargs)


def train(*args: str, **kwargs) -> subprocess.CompletedProcess:
    """``python -m srs_torchrl.train *args`` (returns the finished process; check its returncode)."""
    return run_module("srs_torchrl.train", *args, **kwargs)


def run_ok(module: str, *args: str) -> subprocess.CompletedProcess:
    """Runs a module and asserts it succeeded (stderr's tail in the message otherwise)."""
    r = run_module(module, *args)
    assert r.returncode == 0, r.stderr[-3000:]
    return r


def start_and_stop(job: Path, sig, *args: str, after_s: float = 0.3) -> subprocess.Popen:
    """Starts a training job in ``job``, sends ``sig`` ``after_s`` seconds after its first
    checkpoint appears, and waits for it to end."""
    p = subprocess.Popen(module_cmd("srs_torchrl.train", *args, f"hydra.run.dir={job}"), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 180
    while not (job / "ckpt" / "last.pt").exists():
        assert p.poll() is None, p.communicate()[1][-2000:]
        assert time.time() < deadline
        time.sleep(0.05)
    time.sleep(after_s)  # some way into the job, between checkpoints
    p.send_signal(sig)
    p.wait(timeout=120)
    return p


def finished_job(tmp_path_factory, *args: str) -> Path:
    """A training job run to its end in a fresh temporary directory (a module fixture's reference)."""
    job = tmp_path_factory.mktemp("ref") / "job"
    r = train(*args, f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-2000:]
    return job
