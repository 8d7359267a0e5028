"""Pick-and-place checkpoints: SIGKILL or SIGINT between cycles, then resume, bit-identically.

The default job is the authors' setting (multi-goal, HER with the index sampler: one buffer for
all runs, chunk files in ``ckpt/``, goals drawn from per-batch env seeds); HER through torchrl's
``HERReplayBuffer`` (``agent.her_sampler=torchrl``: one buffer per run, chunks in
``ckpt/replay_run<r>/``) writes the same job, and it and the single-goal job without HER are checked
after SIGKILL too. SIGTERM (what Slurm sends before preemption) stops a job as SIGINT does."""
from __future__ import annotations

import json
import signal
from pathlib import Path

import pytest
import torch
from entrypoints import finished_job, start_and_stop, train
from tensordict import TensorDict

pytest.importorskip("gymnasium_robotics")

from srs_torchrl.training.buffer_checkpoint import BufferCheckpoint  # noqa: E402
from srs_torchrl.training.replay import make_replay_buffer  # noqa: E402

# HSRS: the learned potential's state is part of the checkpoint too
JOB = ["env=pickplace", "shaping=hsrs", "runs=2", "epochs=2", "env.workers=1", "env.parallel=false",
       "agent.cycles=3", "agent.rollouts_per_cycle=1", "agent.batches=2", "agent.test_rollouts=1",
       "agent.buffer_size=200", "agent.batch_size=32", "agent.hidden=16", "env.range_episodes=2", "progress=false",
       "logger=none"]
SINGLE = [*JOB, "env.goal=single", "agent.her=none"]
TORCHRL = [*JOB, "agent.her_sampler=torchrl"]
# buffer_size 200 < 2 epochs x 3 cycles x 50 = 300 transitions per run: the replay wraps around before the end


def chunk_files(job: Path) -> set:
    return {str(p.relative_to(job / "ckpt")) for p in (job / "ckpt").rglob("buffer_*.pt")}


def manifest_files(manifest: dict) -> set:
    if "runs" in manifest:  # HER: one manifest per run's buffer
        return {f"replay_run{r}/{c['file']}" for r, m in enumerate(manifest["runs"]) for c in m["chunks"]}
    return {c["file"] for c in manifest["chunks"]}


def start(job: Path, sig, args=JOB):
    return start_and_stop(job, sig, *args, "checkpoint_interval_s=0")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return finished_job(tmp_path_factory, *JOB)


@pytest.fixture(scope="module")
def reference_single(tmp_path_factory):
    return finished_job(tmp_path_factory, *SINGLE)


def test_both_her_samplers_write_the_same_job(reference, tmp_path_factory):
    """The index sampler draws what HERReplayBuffer draws, in the same order: the same job."""
    job = finished_job(tmp_path_factory, *TORCHRL)
    assert (job / "epochs.csv").read_bytes() == (reference / "epochs.csv").read_bytes()


@pytest.mark.parametrize("variant", ["her", "torchrl", "single"])
def test_sigkill_then_resume_is_bit_identical(variant, request, tmp_path):
    args, reference = {"her": (JOB, "reference"), "torchrl": (TORCHRL, "reference"),  # the same job
                       "single": (SINGLE, "reference_single")}[variant]
    reference = request.getfixturevalue(reference)
    job = tmp_path / "job"
    p = start(job, signal.SIGKILL, args)
    assert p.returncode == -signal.SIGKILL
    assert not (job / "epochs.csv").exists()
    state = torch.load(job / "ckpt" / "last.pt", weights_only=False)
    assert state["position"] != (2, 3)  # stopped before the end
    assert ("runs" in state["buffer"]) == (variant == "torchrl")  # one buffer per run
    assert manifest_files(state["buffer"]) <= chunk_files(job)
    r = train(*args, f"resume={job}", f"hydra.run.dir={tmp_path / 'resume_log'}")
    assert r.returncode == 0, r.stderr[-2000:]
    assert (job / "epochs.csv").read_bytes() == (reference / "epochs.csv").read_bytes()
    assert not chunk_files(job)  # a finished job drops its replay chunks
    ref, res = (json.loads((d / "summary.json").read_text()) for d in (reference, job))
    assert res["env_steps"] == ref["env_steps"] and res["gradient_steps"] == ref["gradient_steps"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_sigint_writes_checkpoint_and_partial_log_then_resumes(sig, reference, tmp_path):
    job = tmp_path / "job"
    p = start(job, sig)
    assert p.returncode == 128 + sig, p.stderr.read()[-2000:] if p.stderr else ""
    partial = json.loads((job / "summary_partial.json").read_text())
    assert partial["partial"] and 0 <= partial["epochs_finished"] < 2 and "resume=" in partial["resume"]
    assert (job / "epochs.csv.partial").exists() and not (job / "summary.json").exists()
    r = train(*JOB, f"resume={job}", f"hydra.run.dir={tmp_path / 'resume_log'}")
    assert r.returncode == 0, r.stderr[-2000:]
    assert (job / "epochs.csv").read_bytes() == (reference / "epochs.csv").read_bytes()
    assert not (job / "summary_partial.json").exists() and not (job / "epochs.csv.partial").exists()


def test_resume_refuses_another_config(reference, tmp_path):
    job = tmp_path / "job"
    start(job, signal.SIGKILL)
    r = train(*[a for a in JOB if not a.startswith("agent.batches")], "agent.batches=3", f"resume={job}",
              f"hydra.run.dir={tmp_path / 'x'}")
    assert r.returncode == 2 and "belongs to another config" in r.stderr and "agent.batches" in r.stderr


def fill(rb, values):
    for v in values:
        rb.extend(TensorDict({"x": torch.full((1, 3), float(v))}, [1, 3]))


def test_buffer_checkpoint_is_incremental_and_survives_wrapping_around(tmp_path):
    """Chunks hold only new transitions; a restored buffer has the same slots, cursor and length."""
    rb = make_replay_buffer(5, 2)
    ck = BufferCheckpoint(tmp_path, rb)
    fill(rb, range(3))
    m1 = ck.save()
    assert [c["n"] for c in m1["chunks"]] == [3]
    fill(rb, range(3, 7))  # 7 writes into 5 slots: slots 0, 1 overwritten, cursor at 2
    m2 = ck.save()
    assert [(c["start"], c["n"]) for c in m2["chunks"]] == [(0, 3), (3, 4)]  # only the new 4 written
    ck.prune()
    again = make_replay_buffer(5, 2)
    BufferCheckpoint(tmp_path, again).load(m2)
    assert len(again) == 5 and again.storage[:5]["x"][:, 0].tolist() == [5.0, 6.0, 2.0, 3.0, 4.0]
    fill(again, [9])
    fill(rb, [9])
    assert torch.equal(again.storage[:5]["x"], rb.storage[:5]["x"])  # the writer continues where it was
    # writes 8..11 overwrite every slot of both earlier chunks: they leave the manifest, their files go
    fill(rb, range(10, 14))
    m3 = ck.save()
    assert [(c["start"], c["n"]) for c in m3["chunks"]] == [(7, 5)]
    assert (tmp_path / "buffer_0_3.pt").exists()  # until the checkpoint that drops it is in place
    ck.prune()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["buffer_7_12.pt"]
    again = make_replay_buffer(5, 2)
    BufferCheckpoint(tmp_path, again).load(m3)
    assert torch.equal(again.storage[:5]["x"], rb.storage[:5]["x"])
    with pytest.raises(ValueError, match="empty buffer"):
        BufferCheckpoint(tmp_path, again).load(m3)
    with pytest.raises(ValueError, match="slots"):
        BufferCheckpoint(tmp_path, make_replay_buffer(6, 2)).load(m3)
    empty = make_replay_buffer(5, 2)
    nothing = BufferCheckpoint(tmp_path / "none", make_replay_buffer(5, 2)).save()
    BufferCheckpoint(tmp_path / "none", empty).load(nothing)
    assert len(empty) == 0


def test_buffer_checkpoint_drops_chunks_a_killed_job_wrote_after_its_checkpoint(tmp_path):
    rb = make_replay_buffer(5, 2)
    ck = BufferCheckpoint(tmp_path, rb)
    fill(rb, range(2))
    manifest = ck.save()
    fill(rb, range(2, 4))
    ck.save()  # a chunk whose checkpoint was never written
    again = make_replay_buffer(5, 2)
    BufferCheckpoint(tmp_path, again).load(manifest)
    assert len(again) == 2 and sorted(p.name for p in tmp_path.iterdir()) == ["buffer_0_2.pt"]
    (tmp_path / "buffer_0_2.pt").unlink()
    with pytest.raises(ValueError, match="missing"):
        BufferCheckpoint(tmp_path, make_replay_buffer(5, 2)).load(manifest)
