"""Checkpoints and resume (SIGKILL; SIGINT, SIGTERM and SIGUSR2, which stop a job with a checkpoint),
no overwriting, clear errors, the NaN stop."""
from __future__ import annotations

import json
import signal
from pathlib import Path

import pytest
from entrypoints import finished_job, start_and_stop, train

JOB = ["runs=1", "episodes=20", "env.max_steps=100", "progress=false", "logger=none"]
#: The guarantees hold on both engines; each job lasts a few seconds there. (The fused engine's
#: torch kernel shares its checkpoint code with the numba one: ``tests/test_sarsa_numba.py``
#: resumes it in process.)
ENGINE_JOBS = {"collector": ["runs=1", "episodes=12", "env.max_steps=100", "progress=false", "logger=none",
                             "engine=collector"],
               # the text's values (lr 0.01, slip): episodes stay long, so the job outlasts the
               # 0.5 s before its signal (the defaults learn the shortest path within 0.2 s)
               "fused": ["runs=1", "episodes=3000", "env.max_steps=1000", "progress=false", "logger=none",
                         "engine=fused", "kernel=numba", "experiment=paper_text_fourrooms"]}


def start(job: Path, sig, engine_job=JOB):
    return start_and_stop(job, sig, *engine_job, "checkpoint_interval_s=0.2", after_s=0.5)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return finished_job(tmp_path_factory, *JOB)


@pytest.fixture(scope="module", params=sorted(ENGINE_JOBS))
def engine_reference(request, tmp_path_factory):
    return ENGINE_JOBS[request.param], finished_job(tmp_path_factory, *ENGINE_JOBS[request.param])


def test_sigkill_then_resume_is_bit_identical(engine_reference, tmp_path):
    engine_job, reference = engine_reference
    job = tmp_path / "job"
    p = start(job, signal.SIGKILL, engine_job)
    assert p.returncode == -signal.SIGKILL
    assert not (job / "episodes.csv").exists()
    r = train(*engine_job, f"resume={job}", f"hydra.run.dir={tmp_path / 'resume_log'}")
    assert r.returncode == 0, r.stderr[-2000:]
    assert (job / "episodes.csv").read_bytes() == (reference / "episodes.csv").read_bytes()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_sigint_writes_checkpoint_and_partial_summary_then_resumes(sig, engine_reference, tmp_path):
    """Ctrl-C, and SIGTERM (what Slurm sends before preemption or the time limit): a checkpoint,
    the partial outputs, exit 128 + signal, then ``resume=`` finishes the job bit-identically."""
    engine_job, reference = engine_reference
    job = tmp_path / "job"
    p = start(job, sig, engine_job)
    err = p.communicate()[1]
    assert p.returncode == 128 + sig, err[-2000:]
    assert f"interrupted by {signal.Signals(sig).name}" in err
    partial = json.loads((job / "summary_partial.json").read_text())
    assert partial["partial"] and len(partial["episodes_finished_per_run"]) == 10
    assert (job / "episodes.csv.partial").exists() and not (job / "summary.json").exists()
    r = train(*engine_job, f"resume={job}", f"hydra.run.dir={tmp_path / 'resume_log'}")
    assert r.returncode == 0, r.stderr[-2000:]
    assert (job / "episodes.csv").read_bytes() == (reference / "episodes.csv").read_bytes()
    assert not (job / "summary_partial.json").exists()


def test_sigusr2_stops_with_a_checkpoint_and_resume_auto_continues_the_job_in_place(tmp_path):
    """SIGUSR2 (submitit's signal before the time limit) stops the job as SIGTERM does; a job
    started again with its own overrides, its own directory and ``resume=auto`` (what a requeued
    submitit job does by itself) finishes it bit-identically; ``resume=auto`` on a fresh directory
    starts a new job."""
    engine_job = ENGINE_JOBS["collector"]
    fresh = tmp_path / "fresh"
    r = train(*engine_job, "resume=auto", f"hydra.run.dir={fresh}")
    assert r.returncode == 0, r.stderr[-2000:]
    job = tmp_path / "job"
    p = start(job, signal.SIGUSR2, engine_job)
    assert p.returncode == 128 + signal.SIGUSR2, p.stderr.read()[-2000:] if p.stderr else ""
    assert (job / "ckpt" / "last.pt").exists() and not (job / "summary.json").exists()
    r = train(*engine_job, "resume=auto", f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-2000:]
    assert (job / "episodes.csv").read_bytes() == (fresh / "episodes.csv").read_bytes()
    r = train(*engine_job, "resume=auto", f"hydra.run.dir={job}")  # finished: never overwritten
    assert r.returncode == 2 and "already holds a job" in r.stderr


def test_resume_refuses_another_config_and_non_job_dirs(reference, tmp_path):
    job = tmp_path / "job"
    slow = ENGINE_JOBS["collector"]  # still running when it is killed (the fused engine may finish first)
    start(job, signal.SIGKILL, slow)
    before = sorted(p.name for p in job.iterdir())
    r = train(*slow, "seed=5", f"resume={job}", f"hydra.run.dir={tmp_path / 'x'}")
    assert r.returncode == 2 and "belongs to another config" in r.stderr and "seed" in r.stderr
    assert sorted(p.name for p in job.iterdir()) == before
    r = train(*JOB, f"resume={tmp_path}", f"hydra.run.dir={tmp_path / 'y'}")
    assert r.returncode == 2 and "not a job directory" in r.stderr


def test_a_finished_job_is_never_overwritten(reference):
    before = (reference / "episodes.csv").read_bytes()
    r = train(*JOB, f"hydra.run.dir={reference}")
    assert r.returncode == 2 and "refusing to overwrite" in r.stderr
    assert (reference / "episodes.csv").read_bytes() == before


@pytest.mark.parametrize(
    "override,match",
    [("shaping.eta=-1", "shaping.eta=-1"), ("agent.lr=nan", "agent.lr=nan"), ("agent.lr=-0.1", "agent.lr=-0.1"),
     ("env.metrics.thresholds=[500,-3]", "env.metrics.thresholds"), ("env.metrics.thresholds=[]", "thresholds")],
)
def test_bad_values_fail_before_training(tmp_path, override, match):
    job = tmp_path / "job"
    r = train(*JOB, override, f"hydra.run.dir={job}")
    assert r.returncode == 2 and match in r.stderr
    assert not (job / "config.yaml").exists()


@pytest.mark.parametrize("engine", ["fused kernel=numba", "fused kernel=torch", "collector"])
def test_non_finite_values_stop_loudly(tmp_path, engine):
    job = tmp_path / "job"
    r = train("runs=1", "episodes=50", "env.max_steps=200", "progress=false", "logger=none", "agent.lr=10",
              "shaping.eta=1e20", "checkpoint_interval_s=0", *f"engine={engine}".split(), f"hydra.run.dir={job}")
    assert r.returncode == 2
    # lr 10 x a TD error of ~1e30 overflows the update first (the Q check), or the TD error itself
    assert ("non-finite td_error" in r.stderr or "non-finite Q value after the update" in r.stderr
            or "non-finite learner parameter" in r.stderr), r.stderr[-2000:]
    assert "of run" in r.stderr and "at step" in r.stderr
    assert "the learner diverged: try a smaller step size (agent.lr=10" in r.stderr  # what to try
    assert (job / "ckpt" / "last.pt").exists()  # the last good checkpoint is kept
