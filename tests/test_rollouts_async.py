"""``agent.rollouts``: the one-cycle policy lag (``lagged``), and the same rollouts collected by a
child process beside the gradient steps (``async``), bit for bit; its checkpoints resume."""
from __future__ import annotations

import json
import signal

import pytest
import torch
from entrypoints import finished_job, start_and_stop, train

pytest.importorskip("gymnasium_robotics")

from hydra import compose, initialize_config_dir  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

from srs_torchrl.config import register_configs  # noqa: E402
from srs_torchrl.train import CONF_DIR  # noqa: E402
from srs_torchrl.training.domains.fetch.build import build_fetch_experiment  # noqa: E402
from srs_torchrl.training.domains.fetch.spec import ddpg_spec  # noqa: E402
from srs_torchrl.training.offpolicy import OffPolicyTrainer  # noqa: E402
from srs_torchrl.training.rollout_actor import actor_rng_state  # noqa: E402

register_configs()
# multi-goal HER, HSRS with the learned potential (the potential's learning travels with the rollouts)
JOB = ["env=pickplace", "shaping=hsrs", "runs=2", "epochs=2", "env.workers=2", "env.parallel=false",
       "agent.cycles=3", "agent.rollouts_per_cycle=1", "agent.batches=2", "agent.test_rollouts=1",
       "agent.buffer_size=400", "agent.batch_size=32", "agent.hidden=16", "env.range_episodes=2", "progress=false",
       "logger=none"]


def rows(job):
    return (job / "epochs.csv").read_bytes()


@pytest.fixture(scope="module")
def lagged(tmp_path_factory):
    return finished_job(tmp_path_factory, *JOB, "agent.rollouts=lagged")


@pytest.fixture(scope="module")
def asynchronous(tmp_path_factory):
    return finished_job(tmp_path_factory, *JOB, "agent.rollouts=async")


def test_async_collects_what_lagged_collects(lagged, asynchronous, tmp_path_factory):
    """The child process's rollouts are the in-process lagged ones: the same job, byte for byte."""
    assert rows(asynchronous) == rows(lagged)
    a, b = (json.loads((d / "summary.json").read_text()) for d in (asynchronous, lagged))
    assert a["env_steps"] == b["env_steps"] and a["gradient_steps"] == b["gradient_steps"] == 2 * 3 * 2
    sync = finished_job(tmp_path_factory, *JOB)
    assert rows(sync) != rows(lagged)  # the lag changes the data (one cycle of gradient steps behind)


def test_async_collects_what_lagged_collects_single_goal_two_rollouts_per_cycle(tmp_path_factory):
    """The single-goal task without HER (its envs are never reseeded: a reset does not depend on what
    came before), two rollout batches per request."""
    single = [*JOB, "env.goal=single", "agent.her=none", "agent.rollouts_per_cycle=2", "epochs=1"]
    jobs = [finished_job(tmp_path_factory, *single, f"agent.rollouts={m}") for m in ("lagged", "async")]
    assert rows(jobs[0]) == rows(jobs[1])


def test_without_updates_and_noise_the_lag_changes_nothing(tmp_path_factory):
    """With no gradient steps and no exploration noise the policy changes only through the normaliser,
    which a request carries as it is after the cycle's rollouts are stored: sync, lagged and async give
    the same job. (Stored goals for the normaliser: relabelling draws from the learner's stream.)"""
    quiet = [*JOB, "agent.batches=0", "agent.noise_eps=0", "agent.random_eps=0", "agent.norm_goals=stored"]
    jobs = [finished_job(tmp_path_factory, *quiet, f"agent.rollouts={m}") for m in ("sync", "lagged", "async")]
    assert rows(jobs[0]) == rows(jobs[1]) == rows(jobs[2])


def make(overrides=()):
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[*JOB, *overrides, "output_dir=/tmp/unused"])
    OmegaConf.resolve(cfg)
    return cfg


def test_a_request_carries_the_policy_from_before_the_gradient_steps():
    """Cycle c + 1's rollouts are requested with the actor weights cycle c's gradient steps start
    from (not those they end with) and with the normaliser after cycle c's rollouts; the request's
    random state is the actor stream's, carried from request to request."""
    cfg = make(["agent.rollouts=lagged", "epochs=1"])
    x = build_fetch_experiment(cfg)
    seen = []  # (explore state at the start of the gradient steps, at their end, the request sent meanwhile)
    try:
        trainer = OffPolicyTrainer(x, epochs=1, cycles=3, rollouts_per_cycle=1, batches=2, test_rollouts=0)
        learn = trainer._learn

        def recording_learn():
            before = {k: v.clone() for k, v in x.explore.state_dict().items()}
            out = learn()
            seen.append((before, {k: v.clone() for k, v in x.explore.state_dict().items()}, trainer._request))
            return out

        trainer._learn = recording_learn
        trainer.run()
    finally:
        x.env.close()
    assert len(seen) == 3 and seen[-1][2] is None  # the job's last cycle requests nothing
    weights = [k for k in seen[0][0] if ".net.weights." in k]  # the actor's (not the normaliser's)
    assert weights
    rngs = []
    for before, after, request in seen[:-1]:
        for k in before:
            assert torch.equal(request.explore[k], before[k]), k
        assert any(not torch.equal(after[k], before[k]) for k in weights)  # the gradient steps moved it
        rngs.append(request.rng)
    assert not torch.equal(rngs[0], rngs[1])  # the stream advances from request to request
    assert not torch.equal(rngs[0], actor_rng_state(cfg.seed))  # the first cycle's noise was drawn from it


def test_sigkill_then_resume_an_async_job_is_bit_identical(asynchronous, tmp_path):
    """A checkpoint holds the request in flight and the actor's stream; the resumed job sends the
    request again and ends as the uninterrupted one."""
    job = tmp_path / "job"
    args = [*JOB, "agent.rollouts=async"]
    p = start_and_stop(job, signal.SIGKILL, *args, "checkpoint_interval_s=0")
    assert p.returncode == -signal.SIGKILL
    state = torch.load(job / "ckpt" / "last.pt", weights_only=False)
    assert state["position"] != (2, 3) and state["rollout_request"] is not None
    r = train(*args, f"resume={job}", f"hydra.run.dir={tmp_path / 'resume_log'}")
    assert r.returncode == 0, r.stderr[-2000:]
    assert rows(job) == rows(asynchronous)


def test_sigint_stops_an_async_job_and_its_rollout_process(tmp_path):
    job = tmp_path / "job"
    p = start_and_stop(job, signal.SIGINT, *JOB, "agent.rollouts=async", "checkpoint_interval_s=0")
    assert p.returncode == 128 + signal.SIGINT
    assert json.loads((job / "summary_partial.json").read_text())["partial"]


def test_a_bad_rollouts_value_is_refused(tmp_path):
    r = train(*JOB, "agent.rollouts=threads", f"hydra.run.dir={tmp_path}")
    assert r.returncode != 0 and "agent.rollouts='threads'" in r.stderr and "async" in r.stderr
    with pytest.raises(ValueError, match="child process on the CPU"):
        ddpg_spec(make(["agent.rollouts=async", "device=cuda"]))
