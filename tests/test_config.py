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


def test_defaults_are_the_reproducing_fourrooms_hsrs_job():
    """The default job is four-rooms HSRS with the authors' code values, which reproduce the paper's
    table (docs/results/fourrooms_authors): lr 0.25, temperature 0.01, no slip, eta 0.1."""
    cfg = make()
    assert cfg.env.name == "fourrooms" and cfg.shaping.name == "hsrs" and cfg.agent.name == "sarsa"
    assert (cfg.runs, cfg.episodes) == (100, 1000)
    assert (cfg.agent.lr, cfg.agent.gamma, cfg.agent.temperature, cfg.shaping.eta) == (0.25, 0.99, 0.01, 0.1)
    assert cfg.env.max_steps == 1000 and list(cfg.env.metrics.thresholds) == [500, 300, 100, 50]
    assert cfg.env.slip == 0.0 and cfg.reproduces == "authors"
    assert make(["shaping=nrs"]).shaping.eta == 0.01


# Every key a reproducing preset could set; the defaults and the preset must agree on all of them.
REPRODUCING = {"fourrooms": "paper_fourrooms_authors", "pinball": "paper_pinball_authors"}


@pytest.mark.parametrize("env", sorted(REPRODUCING))
@pytest.mark.parametrize("shaping", ["none", "hsrs", "rsrs", "nrs"])
def test_each_domain_default_equals_its_reproducing_preset(env, shaping):
    """`env=<domain> shaping=<m>` composes to the same job as the preset that reproduced the paper's
    table in docs/results (its committed job configs), except the multirun's launcher."""
    default = OmegaConf.to_container(make([f"env={env}", f"shaping={shaping}"]))
    preset = OmegaConf.to_container(make([f"experiment={REPRODUCING[env]}", f"shaping={shaping}"]))
    assert default == preset
    committed = Path(__file__).parents[1] / "docs" / "results" / f"{env}_authors" / "jobs"
    job = next(committed.glob(f"*_{env}_{shaping}_seed0"))
    ran = OmegaConf.to_container(OmegaConf.load(job / "config.yaml"))
    for group in ("env", "agent"):
        for key, value in ran[group].items():
            if (group, key) == ("env", "metrics"):  # jobs from before env.metrics.convention were scored ours
                value = {"convention": "ours", **value}
            assert default[group][key] == value, (group, key)
    assert default["shaping"]["eta"] == ran["shaping"]["eta"] and default["reproduces"] == ran["reproduces"]


@pytest.mark.parametrize("shaping", SHAPINGS)
@pytest.mark.parametrize("experiment", [None, *EXPERIMENTS])
def test_every_preset_composes(shaping, experiment):
    overrides = [f"shaping={shaping}"] + ([f"experiment={experiment}"] if experiment else [])
    cfg = make(overrides)
    assert cfg.shaping.name == shaping


def test_authors_preset_values():
    cfg = make(["experiment=fourrooms_authors", "shaping=hsrs"])
    assert (cfg.agent.lr, cfg.agent.temperature, cfg.shaping.eta, cfg.env.slip) == (0.25, 0.01, 0.1, 0.0)
    assert make(["experiment=fourrooms_authors", "shaping=nrs"]).shaping.eta == 0.01


def test_paper_text_presets_are_the_texts_values():
    cfg = make(["experiment=paper_text_fourrooms"])
    assert (cfg.agent.lr, cfg.shaping.eta, cfg.reproduces) == (0.01, 0.01, "paper")
    assert cfg.env.slip == pytest.approx(1 / 3)
    cfg = make(["experiment=paper_text_pinball"])
    assert (cfg.agent.lr, cfg.agent.normalize_step, cfg.env.reward_mode, cfg.shaping.eta) == (0.01, False, "paper", 100)
    for grid, text in [("paper_fourrooms", "paper_text_fourrooms"), ("eta_grid_fourrooms", "paper_text_fourrooms"),
                       ("paper_pinball", "paper_text_pinball"), ("eta_grid_pinball", "paper_text_pinball")]:
        a, b = make([f"experiment={grid}", "shaping=hsrs"]), make([f"experiment={text}", "shaping=hsrs"])
        assert OmegaConf.to_container(a.env) == OmegaConf.to_container(b.env), grid
        assert OmegaConf.to_container(a.agent) == OmegaConf.to_container(b.agent), grid


def test_pinball_defaults_are_the_reproducing_job():
    cfg = make(["env=pinball"])
    assert cfg.env.name == "pinball" and cfg.agent.name == "actor_critic" and cfg.shaping.name == "hsrs"
    assert (cfg.runs, cfg.episodes, cfg.env.max_steps) == (100, 250, 10000)  # pinball's own episode budget
    assert (cfg.agent.lr, cfg.agent.gamma, cfg.agent.order, cfg.agent.variant) == (0.001, 0.99, 3, "paper")
    assert cfg.agent.normalize_step and cfg.env.reward_mode == "goal_only"
    assert cfg.shaping.eta == 1000 and cfg.env.map == "simple" and cfg.reproduces == "authors"
    assert make(["env=pinball", "shaping=nrs"]).shaping.eta == 100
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
