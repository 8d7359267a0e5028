"""The Hydra config tree: every preset composes; typos and wrong types fail at compose time."""
from __future__ import annotations

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from srs_torchrl.config import register_configs
from srs_torchrl.train import CONF_DIR

register_configs()
SHAPINGS = [p.stem for p in (Path(CONF_DIR) / "shaping").glob("*.yaml")]
EXPERIMENTS = [p.stem for p in (Path(CONF_DIR) / "experiment").glob("*.yaml")]


def make(overrides=()):
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=list(overrides) + ["output_dir=/tmp/unused"])
    OmegaConf.resolve(cfg)
    return cfg


def test_defaults_are_the_paper_fourrooms_hsrs_job():
    cfg = make()
    assert cfg.env.name == "fourrooms" and cfg.shaping.name == "hsrs" and cfg.agent.name == "sarsa"
    assert (cfg.runs, cfg.episodes) == (100, 1000)
    assert (cfg.agent.lr, cfg.agent.gamma, cfg.shaping.eta) == (0.01, 0.99, 0.01)
    assert cfg.env.max_steps == 1000 and list(cfg.env.metrics.thresholds) == [500, 300, 100, 50]
    assert cfg.env.slip == pytest.approx(1 / 3)


@pytest.mark.parametrize("shaping", SHAPINGS)
@pytest.mark.parametrize("experiment", [None, *EXPERIMENTS])
def test_every_preset_composes(shaping, experiment):
    overrides = [f"shaping={shaping}"] + ([f"experiment={experiment}"] if experiment else [])
    cfg = make(overrides)
    assert cfg.shaping.name == shaping


def test_authors_preset_values():
    cfg = make(["experiment=fourrooms_authors", "shaping=hsrs"])
    assert (cfg.agent.lr, cfg.agent.temperature, cfg.shaping.eta) == (0.25, 0.01, 0.1)
    assert make(["experiment=fourrooms_authors", "shaping=nrs"]).shaping.eta == 0.01


def test_pinball_defaults_are_the_paper_job():
    cfg = make(["env=pinball"])
    assert cfg.env.name == "pinball" and cfg.agent.name == "actor_critic" and cfg.shaping.name == "hsrs"
    assert (cfg.runs, cfg.episodes, cfg.env.max_steps) == (100, 250, 10000)  # pinball's own episode budget
    assert (cfg.agent.lr, cfg.agent.gamma, cfg.agent.order, cfg.agent.variant) == (0.01, 0.99, 3, "paper")
    assert cfg.shaping.eta == 100 and cfg.env.map == "simple" and cfg.env.reward_mode == "paper"
    assert list(cfg.env.metrics.thresholds) == [3000, 2000, 1000, 500] and cfg.env.metrics.smoothing == 10
    assert cfg.env.achiever.kind == "radius" and list(cfg.env.achiever.indices) == [0, 1]
    assert make(["env=pinball", "episodes=20"]).episodes == 20
    assert make(["env=fourrooms"]).episodes == 1000


def test_pinball_authors_preset_values():
    cfg = make(["experiment=pinball_authors", "shaping=hsrs"])
    assert (cfg.env.name, cfg.agent.lr, cfg.agent.normalize_step, cfg.env.reward_mode) == (
        "pinball", 0.001, True, "goal_only")
    assert cfg.shaping.eta == 1000 and make(["experiment=pinball_authors", "shaping=nrs"]).shaping.eta == 100


def test_overrides():
    cfg = make(["runs=10", "episodes=200", "seed=3", "shaping.eta=0.1", "env.max_steps=500", "agent.lr=0.5"])
    assert (cfg.runs, cfg.episodes, cfg.seed, cfg.shaping.eta, cfg.env.max_steps, cfg.agent.lr) == (
        10, 200, 3, 0.1, 500, 0.5)


@pytest.mark.parametrize(
    "override,match",
    [
        ("env.max_step=5", "max_step"),
        ("shaping=hsr", "hsr"),
        ("runs=abc", "runs"),
        ("agent.lr=fast", "lr"),
        ("nonsense=1", "nonsense"),
    ],
)
def test_typos_and_wrong_types_fail_at_compose_time(override, match):
    with pytest.raises(ConfigCompositionException, match=match):
        make([override])
