"""The fused engine (kernel=torch) and the Collector engine hold the same parameters after every
step, not only the same episode log: two engines whose weights drift apart by an ulp write the
same CSV until an action flips (issue 21: on an AMD EPYC two pinball cases passed the CSV check
with weights that differed from steps 907 and 690 on).

Each engine is driven one iteration at a time with its own torch random stream (the two streams
are swapped around each call, as if each ran alone). The fused engine learns transition ``t`` in
its iteration ``t``; the Collector learns it one iteration later, when ``a'`` arrives (or in the
same iteration where its last episode ends), so the parameters are compared at that lag.
"""
from __future__ import annotations

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

from srs_torchrl.config import register_configs
from srs_torchrl.config_dir import CONF_DIR
from srs_torchrl.training.builders import build_experiment
from srs_torchrl.training.runner import make_engine

register_configs()


class _Driven:
    """One engine of one job, stepped by hand with its own torch random stream."""

    def __init__(self, tmp_path, overrides):
        with initialize_config_dir(CONF_DIR, version_base="1.3"):
            cfg = compose("config", overrides=[f"output_dir={tmp_path}", "progress=false", "logger=none", *overrides])
        torch.manual_seed(cfg.seed)  # as run_job does
        self.x = build_experiment(cfg)
        self.engine = make_engine(cfg, self.x)
        self.engine._open(None)
        self.rng = torch.get_rng_state()
        self.done = False

    def step(self) -> bool:
        torch.set_rng_state(self.rng)
        self.done = self.engine._iterate()
        self.engine.stats.iterations += 1
        self.rng = torch.get_rng_state()
        return self.done

    def parameters(self) -> list[torch.Tensor]:
        return [p.detach().clone() for p in self.x.loss.parameters()]


def assert_stepwise_equal(tmp_path, overrides, max_iterations=20_000) -> _Driven:
    fused = _Driven(tmp_path / "fused", [*overrides, "engine=fused", "kernel=torch"])
    collector = _Driven(tmp_path / "collector", [*overrides, "engine=collector"])
    assert type(fused.engine).__name__.startswith("Fused") and type(collector.engine).__name__ == "CollectorEngine"
    before = fused.parameters()
    assert all(torch.equal(a, b) for a, b in zip(before, collector.parameters()))
    collector.step()  # collects transition 0; learns nothing yet
    changed = 0
    for t in range(max_iterations):
        fused.step()
        if not collector.done:
            collector.step()
        if collector.done and not fused.done:
            continue  # the Collector learned the job's last transition with the one before: catch up
        for i, (a, b) in enumerate(zip(fused.parameters(), collector.parameters())):
            if not torch.equal(a, b):
                diff = (a != b).nonzero()[0].tolist()
                raise AssertionError(f"parameter {i} differs after transition {t}, first at index {diff}: "
                                     f"{a[tuple(diff)].item()!r} vs {b[tuple(diff)].item()!r}")
        changed += int(any(not torch.equal(a, b) for a, b in zip(before, fused.parameters())))
        before = fused.parameters()
        if fused.done:
            break
    assert fused.done and collector.done, "the two engines did not end on the same transition"
    assert changed > 0  # the parameters did move along the way
    for name, column in fused.engine.episode_log.data.items():
        assert torch.equal(column, collector.engine.episode_log.data[name]), name
    assert torch.equal(fused.engine.episode_log.filled, collector.engine.episode_log.filled)
    return fused


def _runs_left_the_batch(driven: _Driven) -> bool:
    steps = driven.engine.episode_log.data["steps"].sum(1)
    return len(set(steps.tolist())) > 1  # runs needed different numbers of steps: they finished apart


def near_target_map(tmp_path, name: str) -> str:
    """The shipped map ``name`` (its obstacles, its start) with the target moved near the start,
    so that random early policies reach it: episodes end both ways and runs leave the batch."""
    lines = (Path(__file__).parents[1] / "srs_torchrl" / "data" / "pinball" / "maps" / f"{name}.cfg").read_text().splitlines()
    start = next(line.split() for line in lines if line.startswith("start"))
    x, y = float(start[1]), float(start[2])
    out = tmp_path / f"{name}_near.cfg"
    out.write_text("\n".join(f"target {x + 0.08:.3f} {y - 0.08:.3f} 0.07" if line.startswith("target") else line
                             for line in lines) + "\n")
    return str(out)


# Pinball: the shipped maps' obstacles (empty: none; simple; hard), each shaping, runs leaving the
# batch at different steps; runs=1 is one run per human series (10 runs), RSRS one per random
# series; the paper's text learner (unnormalised, lr 0.01, rewards -1/-5) and the advantage
# variant on some cases.
PINBALL = [(m, s) for m in ("empty", "simple", "hard") for s in ("none", "hsrs", "rsrs", "nrs")]
EXTRA = {("empty", "nrs"): ["experiment=paper_text_pinball"], ("hard", "none"): ["experiment=paper_text_pinball"],
         ("simple", "nrs"): ["agent.variant=advantage"]}


@pytest.mark.parametrize("map_name,shaping", PINBALL, ids=[f"{m}-{s}" for m, s in PINBALL])
def test_pinball_engines_agree_step_by_step(tmp_path, map_name, shaping):
    runs = 4 if shaping == "none" else 1  # the base learner has no series: runs in total
    overrides = [*EXTRA.get((map_name, shaping), []), "env=pinball", f"runs={runs}", "episodes=2", "env.max_steps=300",
                 f"env.map={near_target_map(tmp_path, map_name)}", f"shaping={shaping}"]
    fused = assert_stepwise_equal(tmp_path, overrides)
    assert _runs_left_the_batch(fused)
    assert bool(fused.engine.episode_log.data["terminated"].any())


FOURROOMS = ["none", "hsrs", "rsrs", "nrs", "nrs shaping.variant=authors", "nrs shaping.variant=entry_bonus"]


@pytest.mark.parametrize("method", FOURROOMS)
def test_fourrooms_engines_agree_step_by_step(tmp_path, method):
    overrides = ["env.goal=40", "env.max_steps=150", "runs=3", "episodes=6", "env.slip=0.3333333333333333",
                 f"shaping={method.split()[0]}", *method.split()[1:]]
    fused = assert_stepwise_equal(tmp_path, overrides)
    assert _runs_left_the_batch(fused)
    assert bool(fused.engine.episode_log.data["terminated"].any())
