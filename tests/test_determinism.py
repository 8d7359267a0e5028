"""Same config and seed, same episodes: `python -m srs_torchrl.train` is reproducible byte for byte."""
from __future__ import annotations

import json

import pytest
import yaml
from entrypoints import train

TINY = ["runs=2", "episodes=3", "env.max_steps=60", "progress=false", "logger=none"]


@pytest.fixture(scope="module")
def jobs(tmp_path_factory):
    """Three tiny jobs: seed 3 twice and seed 4 once.

    The goal is moved next to the start (``env.goal=12``: cell (2, 3)) and the subgoals onto
    the first cells around it, so that within 60 steps episodes end at varied lengths and
    subgoals are hit: with the paper's far goal every episode of this budget is a 60-step
    time-out with no subgoal and the episode logs of any two seeds would be equal.
    """
    tmp = tmp_path_factory.mktemp("determinism")
    sg = tmp / "near.csv"
    sg.write_text("series,order,state\n1,1,1\n1,2,11\n2,1,10\n2,2,2\n")
    common = [*TINY, "env.goal=12", f"shaping.subgoals={sg}"]
    out = {}
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        job = tmp / name
        r = train(*common, f"seed={seed}", f"hydra.run.dir={job}", timeout=300)
        assert r.returncode == 0, r.stderr[-3000:]
        out[name] = job
    return out


def test_same_seed_gives_byte_identical_episodes(jobs):
    a = (jobs["a"] / "episodes.csv").read_bytes()
    assert a == (jobs["b"] / "episodes.csv").read_bytes()
    rows = a.decode().splitlines()
    assert len(rows) == 1 + 2 * 2 * 3  # header + 2 series x 2 runs x 3 episodes
    # Not a degenerate log: lengths vary, some episodes reach the goal, some subgoals are hit.
    header = rows[0].split(",")
    cols = {k: [r.split(",")[header.index(k)] for r in rows[1:]] for k in ("steps", "terminated", "subgoals")}
    assert len(set(cols["steps"])) > 1 and "1" in cols["terminated"] and set(cols["subgoals"]) != {"0"}
    sa, sb = (json.loads((jobs[k] / "summary.json").read_text()) for k in "ab")
    assert sa["per_run"] == sb["per_run"] and sa["time_to_threshold"] == sb["time_to_threshold"]


def test_another_seed_gives_other_episodes(jobs):
    assert (jobs["a"] / "episodes.csv").read_bytes() != (jobs["c"] / "episodes.csv").read_bytes()


def test_the_seed_is_recorded(jobs):
    for name, seed in (("a", 3), ("c", 4)):
        assert json.loads((jobs[name] / "summary.json").read_text())["seed"] == seed
        assert yaml.safe_load((jobs[name] / "config.yaml").read_text())["seed"] == seed
