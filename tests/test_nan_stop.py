"""The NaN stop names the same failure on every engine: the run's 1-based env step and the run.

Four-rooms SARSA is bit-identical across the Collector engine and both fused kernels, so an
overflowing job (lr and eta 1e30) fails at the same transition on all three. Each engine reports
the first failure in time (the earliest step, then the lowest run), whatever order it visits
runs and steps in. Pinball's weights, overflowed by an update, show in the next step's logits
in the fused engines and in the Collector engine's check after the update: all three name the
update's step.
"""
from __future__ import annotations

import re

import pytest
import torch
from hydra import compose, initialize_config_dir

from srs_torchrl.config import register_configs
from srs_torchrl.config_dir import CONF_DIR
from srs_torchrl.training.builders import build_experiment
from srs_torchrl.training.checkpoint import NonFiniteError
from srs_torchrl.training.runner import make_engine

register_configs()


def failure_message(tmp_path, *overrides) -> str:
    """The NaN stop's message of a job that must fail."""
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[f"output_dir={tmp_path}", "progress=false", "logger=none", *overrides])
    torch.manual_seed(cfg.seed)
    with pytest.raises(NonFiniteError) as e:
        make_engine(cfg, build_experiment(cfg)).run()
    return str(e.value)


def failure(tmp_path, *overrides) -> tuple[int, int]:
    """``(step, run)`` the NaN stop of a job names."""
    message = failure_message(tmp_path, *overrides)
    m = re.search(r"at step (\d+) of run (\d+)", message)
    assert m, message
    return int(m.group(1)), int(m.group(2))


def test_four_rooms_engines_name_the_same_step_and_run(tmp_path):
    job = ["runs=1", "episodes=5", "env.max_steps=200", "agent.lr=1e30", "shaping.eta=1e30", "shaping=hsrs"]
    got = {name: failure(tmp_path / name, *job, *extra) for name, extra in
           (("numba", ["kernel=numba"]), ("torch", ["kernel=torch"]), ("collector", ["engine=collector"]))}
    assert len(set(got.values())) == 1, got
    assert got["numba"][0] > 1  # not the first step: the step count is the run's own



def test_pinball_engines_name_the_update_that_overflowed(tmp_path):
    # A huge step size overflows the weights in an update. The fused engines see it in the next
    # step's logits or TD error and name the update's step, as the Collector engine's check after
    # the update does. The torch kernel and the Collector engine step the same float32 numbers:
    # the same step and run. The numba kernel computes the features in float64 (the same in
    # distribution, not bit for bit: its trajectories part after some steps), so it names the
    # same kind of failure, at its own trajectory's step.
    job = ["env=pinball", "runs=1", "episodes=2", "env.max_steps=300", "agent.lr=1e30", "shaping=hsrs"]
    got = {name: failure_message(tmp_path / name, *job, *extra) for name, extra in
           (("numba", ["kernel=numba"]), ("torch", ["kernel=torch"]), ("collector", ["engine=collector"]))}
    where = {name: re.search(r"at step (\d+) of run (\d+)", m).groups() for name, m in got.items()}
    assert where["torch"] == where["collector"], got
    assert int(where["torch"][0]) > 1  # the run's own step count
    assert all("learner parameter after the update" in m for m in got.values()), got
