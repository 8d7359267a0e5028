"""The NaN stop names the same failure on every engine: the run's 1-based env step and the run.

Four-rooms SARSA is bit-identical across the Collector engine and both fused kernels, so an
overflowing job (lr and eta 1e30) fails at the same transition on all three. Each engine reports
the first failure in time (the earliest step, then the lowest run), whatever order it visits
runs and steps in. (Pinball: the fused engines see overflowed actor weights in the next step's
logits, the Collector engine in its parameter check after the update, one step earlier.)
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


def failure(tmp_path, *overrides) -> tuple[int, int]:
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[f"output_dir={tmp_path}", "progress=false", "logger=none", *overrides])
    torch.manual_seed(cfg.seed)
    engine = make_engine(cfg, build_experiment(cfg))
    with pytest.raises(NonFiniteError) as e:
        engine.run()
    m = re.search(r"at step (\d+) of run (\d+)", str(e.value))
    assert m, str(e.value)
    return int(m.group(1)), int(m.group(2))


def test_four_rooms_engines_name_the_same_step_and_run(tmp_path):
    job = ["runs=1", "episodes=5", "env.max_steps=200", "agent.lr=1e30", "shaping.eta=1e30", "shaping=hsrs"]
    got = {name: failure(tmp_path / name, *job, *extra) for name, extra in
           (("numba", ["kernel=numba"]), ("torch", ["kernel=torch"]), ("collector", ["engine=collector"]))}
    assert len(set(got.values())) == 1, got
    assert got["numba"][0] > 1  # not the first step: the step count is the run's own

