"""Pinball end to end: the real entry point on tiny budgets, maps, subgoal checks and pictures."""
from __future__ import annotations

import csv
import json
import logging
import re
from pathlib import Path

import pytest
import torch
from entrypoints import run_module, train
from hydra import compose, initialize_config_dir

from srs_torchrl.config import register_configs
from srs_torchrl.envs import PinballMap
from srs_torchrl.plots.pinball import draw_pinball, save_pinball_figure
from srs_torchrl.train import CONF_DIR
from srs_torchrl.training.builders import build_base_env, build_series, pinball_map

register_configs()
TINY = ["env=pinball", "runs=1", "episodes=2", "env.max_steps=100", "progress=false"]
PNG = b"\x89PNG"
MY_MAP = """# a box with one square obstacle
ball 0.02
target 0.9 0.1 0.04
start 0.1 0.9
polygon 0.0 0.0 0.0 0.01 1.0 0.01 1.0 0.0
polygon 0.0 0.0 0.01 0.0 0.01 1.0 0.0 1.0
polygon 0.0 1.0 0.0 0.99 1.0 0.99 1.0 1.0
polygon 1.0 1.0 0.99 1.0 0.99 0.0 1.0 0.0
polygon 0.4 0.4 0.6 0.4 0.6 0.6 0.4 0.6
"""


def read_episodes(job: Path):
    with (job / "episodes.csv").open() as f:
        return list(csv.DictReader(f))


def config(*overrides):
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        return compose("config", overrides=["env=pinball", "output_dir=/tmp/unused", *overrides])


def test_hsrs_job_writes_the_four_rooms_outputs_with_pinball_thresholds(tmp_path):
    job = tmp_path / "job"  # the paper's text values: its -1 / -5 rewards are checked below
    r = train(*TINY, "experiment=paper_text_pinball", "shaping=hsrs", f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-3000:]
    rows = read_episodes(job)
    assert len(rows) == 10 * 1 * 2  # 10 participant series x 1 run x 2 episodes
    assert {int(x["series"]) for x in rows} == {2, 3, 4, 6, 7, 9, 10, 11, 12, 13}
    for row in rows:
        steps, term = int(row["steps"]), int(row["terminated"])
        assert 1 <= steps <= 100 and (term == 1 or steps == 100)
        env_return = float(row["env_return"])  # -1 / -5 per step, +10000 at the target
        assert -5 * steps <= env_return - 10000 * term <= -steps
        assert 0 <= int(row["subgoals"]) <= 2
    summary = json.loads((job / "summary.json").read_text())
    assert summary["env"] == "pinball" and summary["method"] == "hsrs"
    assert summary["runs"] == 10 and summary["episodes"] == 2 and summary["smoothing"] == 10
    assert set(summary["time_to_threshold"]) == {"3000", "2000", "1000", "500"}
    cfg = (job / "config.yaml").read_text()
    for line in ("map: simple", "max_steps: 100", "eta: 100.0", "name: actor_critic", "order: 3", "lr: 0.01"):
        assert line in cfg
    assert list((job / "tb").rglob("events.out.tfevents*"))


def test_hard_map_with_the_authors_preset_and_the_advantage_variant(tmp_path):
    job = tmp_path / "job"
    r = train(*TINY, "experiment=pinball_authors", "env.map=hard", "shaping=nrs", "agent.variant=advantage",
              "env.max_steps=50", "logger=none", f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-3000:]
    rows = read_episodes(job)
    assert len(rows) == 20
    assert all(float(x["env_return"]) in (0.0, 10000.0) for x in rows)  # goal_only rewards
    cfg = (job / "config.yaml").read_text()
    assert "map: hard" in cfg and "normalize_step: true" in cfg and "variant: advantage" in cfg


def test_user_map_and_subgoal_files(tmp_path):
    m = tmp_path / "my_map.cfg"
    m.write_text(MY_MAP)
    sg = tmp_path / "my_subgoals.csv"
    sg.write_text("series,order,x,y,radius\n5,1,0.2,0.8,0.05\n5,2,0.7,0.3,0.04\n6,1,0.3,0.7,0.04\n")
    job = tmp_path / "job"
    r = train(*TINY, f"env.map={m}", f"shaping.subgoals={sg}", "episodes=1", "env.max_steps=50", "logger=none",
              f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-3000:]
    assert {x["series"] for x in read_episodes(job)} == {"5", "6"}


@pytest.mark.parametrize(
    "kind,content,match",
    [("map", MY_MAP.replace("ball 0.02", "ball 0.02 0.03"), r"my_file:2: expected 'ball RADIUS'"),
     ("subgoals", "series,order,x,y,radius\n5,1,0.2,0.8,0.04\n5,2,0.5,0.5,0.04\n",
      r"subgoal 2 of series 5 at \(0.5, 0.5\) is inside an obstacle")],
    ids=["bad_map_file", "subgoal_in_obstacle"],
)
def test_bad_map_or_subgoal_inside_an_obstacle_fails_before_training(tmp_path, kind, content, match):
    path = tmp_path / "my_file"
    path.write_text(content)
    args = [f"env.map={path}"] if kind == "map" else [f"env.map={tmp_path / 'm.cfg'}", f"shaping.subgoals={path}"]
    (tmp_path / "m.cfg").write_text(MY_MAP)
    job = tmp_path / "job"
    r = train(*TINY, *args, f"hydra.run.dir={job}")
    assert r.returncode != 0
    assert re.search(match, r.stderr), r.stderr[-2000:]
    assert not (job / "episodes.csv").exists()


def test_unknown_map_name():
    with pytest.raises(ValueError, match=r"env.map='simpel': neither a standard map"):
        pinball_map("simpel")


def test_shipped_random_series_warn_about_their_points_in_obstacles(caplog):
    cfg = config("shaping=rsrs")
    probe = build_base_env(cfg.env, 1, "cpu", 0)
    with caplog.at_level(logging.WARNING):
        series, extra = build_series(cfg, probe)
    assert series.num_series == 10 and torch.allclose(extra["radius"], torch.full((10, 2), 0.04))
    text = caplog.text
    for where in ("subgoal 1 of series 2", "subgoal 1 of series 6", "subgoal 2 of series 8"):
        assert where in text
    assert "series 4" not in text  # only the three in obstacles
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        build_series(config("shaping=hsrs"), probe)  # the participants' are all in free space
    assert "obstacle" not in caplog.text


def test_generated_series_are_in_free_space_and_seeded():
    cfg = config("shaping=rsrs", "shaping.subgoals=generate", "shaping.generate_series=50", "shaping.generate_seed=3")
    probe = build_base_env(cfg.env, 1, "cpu", 0)
    a, extra = build_series(cfg, probe)
    b, _ = build_series(cfg, probe)
    assert a.centres.shape == (50, 2, 2) and torch.equal(a.centres, b.centres)
    assert torch.all(extra["radius"] == 0.04)  # the target's radius
    pmap: PinballMap = probe.map
    assert pmap.is_free(a.centres.reshape(-1, 2).double(), margin=0.039).all()


def test_render_a_state_with_subgoals(tmp_path):
    out = save_pinball_figure(tmp_path / "fig" / "state.png", "simple", state=[0.2, 0.9, 1.0, -0.5],
                              subgoals="human", title="participants")
    assert out.read_bytes()[:4] == PNG
    ax = draw_pinball("hard", subgoals={1: [[0.5, 0.5]], 2: [[0.3, 0.3], [0.6, 0.2]]}, radius=0.05)
    assert len(ax.patches) == len(PinballMap.standard("hard").polygons) + 1 + 3  # polygons, target, subgoals
    r = run_module("srs_torchrl.plots.pinball", "--subgoals", "random", "--state", "0.5", "0.5", "0", "0", "--out",
                   str(tmp_path / "cli.png"), timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert (tmp_path / "cli.png").read_bytes()[:4] == PNG
