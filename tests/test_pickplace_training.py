"""The pick-and-place trainer: replay alignment of the shaping, and the real entry point."""
from __future__ import annotations

import csv
import json

import pytest
import torch
from entrypoints import train

pytest.importorskip("gymnasium_robotics")

from hydra import compose, initialize_config_dir  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

from srs_torchrl.config import register_configs  # noqa: E402
from srs_torchrl.train import CONF_DIR  # noqa: E402
from srs_torchrl.training.domains.fetch.build import build_fetch_experiment  # noqa: E402
from srs_torchrl.training.offpolicy import OffPolicyTrainer  # noqa: E402
from srs_torchrl.training.replay import store_rollouts  # noqa: E402

register_configs()
TINY = ["runs=2", "epochs=1", "env.workers=2", "env.parallel=false", "agent.cycles=1", "agent.rollouts_per_cycle=1",
        "agent.batches=1", "agent.test_rollouts=1", "agent.buffer_size=1000", "agent.batch_size=64", "agent.hidden=16",
        "env.range_episodes=2"]
SINGLE = ["env.goal=single", "agent.her=none"]  # the plain replay buffer (tests/test_pickplace_her.py: HER)


def make(overrides=()):
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=["env=pickplace", *TINY, *overrides, "output_dir=/tmp/unused"])
    OmegaConf.resolve(cfg)
    return cfg


def test_paper_defaults_compose():
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=["env=pickplace", "output_dir=/tmp/unused"])
    OmegaConf.resolve(cfg)
    assert cfg.agent.name == "ddpg" and cfg.shaping.potential == "learned" and cfg.shaping.eta == 1.0
    # the authors' run: 6 workers of one env each, 200 epochs, multi-goal, HER 'future' k 4
    assert (cfg.epochs, cfg.episodes, cfg.runs, cfg.env.workers, cfg.env.max_steps) == (200, None, 10, 6, 50)
    assert (cfg.env.goal, cfg.agent.her, cfg.agent.replay_k) == ("multi", "future", 4)
    ag = cfg.agent
    assert (ag.gamma, ag.hidden, ag.layers, ag.polyak, ag.action_l2, ag.noise_eps, ag.random_eps) == (
        0.98, 256, 3, 0.95, 1.0, 0.2, 0.3)
    assert (ag.cycles, ag.batches, ag.batch_size, ag.rollouts_per_cycle, ag.test_rollouts) == (50, 40, 1536, 1, 10)
    assert list(cfg.env.metrics.thresholds) == [0.2, 0.4, 0.6, 0.8]
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        single = compose("config", overrides=["experiment=pickplace_single_goal", "output_dir=/tmp/unused"])
    OmegaConf.resolve(single)  # the paper's text: single goal, no HER, ten workers of two rollouts
    assert (single.env.goal, single.agent.her, single.env.workers, single.epochs) == ("single", "none", 10, 200)
    assert (single.agent.rollouts_per_cycle, single.agent.batch_size, single.agent.buffer_size) == (2, 256, 1000000)
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        nrs = compose("config", overrides=["env=pickplace", "shaping=nrs", "output_dir=/tmp/unused"])
        four = compose("config", overrides=["output_dir=/tmp/unused"])
    assert nrs.shaping.potential == "naive" and four.shaping.potential == "counter"  # other domains unchanged


def test_fetchreach_sanity_preset_composes():
    """env=fetchreach is the measured sanity job: HER, no subgoals, Baselines' behaviour policy."""
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=["env=fetchreach", "output_dir=/tmp/unused"])
        named = compose("config", overrides=["env=fetchreach", "shaping=nrs", "output_dir=/tmp/unused"])
        old = compose("config", overrides=["experiment=fetchreach_single_goal", "output_dir=/tmp/unused"])
        push = compose("config", overrides=["env=fetchpush", "output_dir=/tmp/unused"])
    for c in (cfg, old, push):
        OmegaConf.resolve(c)
    assert cfg.shaping.name == "none" and named.shaping.name == "nrs"  # the command line still wins
    assert (cfg.runs, cfg.env.workers, cfg.env.parallel, cfg.epochs, cfg.env.goal) == (3, 2, False, 5, "multi")
    assert (cfg.agent.her, cfg.agent.random_eps, cfg.agent.cycles, cfg.agent.rollouts_per_cycle) == (
        "future", 0.3, 10, 1)
    assert (cfg.agent.noise_eps, cfg.agent.batches, cfg.agent.gamma) == (0.2, 40, 0.98)  # Baselines' otherwise
    # the earlier single-goal check, as measured
    assert (old.runs, old.env.workers, old.epochs, old.env.goal, old.agent.her) == (4, 2, 16, "single", "none")
    assert (old.agent.random_eps, old.agent.cycles, old.agent.test_rollouts, old.agent.rollouts_per_cycle) == (
        1.0, 10, 5, 2)
    assert (push.env.gym_id, push.agent.her, push.shaping.name, push.agent.cycles) == (
        "FetchPush-v4", "future", "none", 50)


def collect(trainer, batches=2):
    """Runs the trainer's own collection and storage for ``batches`` rollouts; returns the raw data."""
    from torchrl.collectors import Collector

    x = trainer.x
    collector = Collector(x.env, x.explore, frames_per_batch=trainer.n_envs * x.max_steps, total_frames=-1,
                          reset_at_each_iter=True)
    raw = []
    try:
        for data, _ in zip(collector, range(batches)):
            store_rollouts(trainer.x, data, trainer.recompute)
            raw.append(data.clone())
    finally:
        collector.shutdown(close_env=False)
    return raw


def test_replay_keeps_each_transition_with_its_own_shaping_and_run():
    cfg = make(["shaping=hsrs", "shaping.potential=counter", "shaping.eta=0.5", *SINGLE,
                # wide boxes, so that random exploration reaches subgoals within a few episodes
                "env.subgoal_margin=0.25"])
    x = build_fetch_experiment(cfg)
    try:
        trainer = OffPolicyTrainer(x, epochs=1, cycles=1, rollouts_per_cycle=1, batches=0, test_rollouts=0)
        raw = collect(trainer, batches=2)
        steps = torch.cat([d["next", "subgoal_count"] for d in raw], 1)
        assert steps.max() >= 1  # some subgoal was reached, so the check below means something
        # where each transition came from: (run, observation bytes)
        origin = {}
        for d in raw:
            for b in range(trainer.n_envs):
                for t in range(x.max_steps):
                    origin[d["observation"][b, t].numpy().tobytes() + d["action"][b, t].numpy().tobytes()] = (
                        b // x.workers, d[b, t])
        gamma, eta = cfg.agent.gamma, cfg.shaping.eta
        for _ in range(3):
            batch = trainer.sample()
            assert batch.batch_size == (x.runs, cfg.agent.batch_size)
            for r in range(x.runs):
                for i in range(batch.shape[1]):
                    tr = batch[r, i]
                    run, source = origin[tr["observation"].numpy().tobytes() + tr["action"].numpy().tobytes()]
                    assert run == r  # row r holds only run r's transitions
                    for key in (("next", "observation"), ("next", "reward"), ("next", "env_reward"),
                                "subgoal_count", ("next", "subgoal_count")):
                        assert torch.equal(tr[key], source[key]), key
            # the shaping term stored with each transition is the one of its own subgoal counts
            c, c2 = batch["subgoal_count"].float(), batch["next", "subgoal_count"].float()
            shaping = batch["next", "reward"] - batch["next", "env_reward"]
            torch.testing.assert_close(shaping, gamma * eta * c2 - eta * c)
            assert bool(((c2 - c) >= 0).all() and ((c2 - c) <= 1).all())
        assert batch["observation_norm"].abs().max() <= cfg.agent.norm_clip
    finally:
        x.env.close()


def test_learned_potential_shaping_is_recomputed_at_sample_time():
    cfg = make(["shaping=hsrs", "env.subgoal_margin=0.25", *SINGLE])
    x = build_fetch_experiment(cfg)
    try:
        trainer = OffPolicyTrainer(x, epochs=1, cycles=1, rollouts_per_cycle=1, batches=0, test_rollouts=0)
        assert trainer.recompute
        collect(trainer, batches=1)
        values = torch.tensor([[-3.0, -2.0, -1.0], [-30.0, -20.0, -10.0]])
        x.shaping.potential.values.copy_(values)  # as if the potential had learned since
        batch = trainer.sample()
        z, z2 = batch["subgoal_node"].squeeze(-1), batch["next", "subgoal_node"].squeeze(-1)
        rows = torch.arange(x.runs).unsqueeze(-1)
        expected = batch["next", "env_reward"].squeeze(-1) + cfg.agent.gamma * values[rows, z2] - values[rows, z]
        torch.testing.assert_close(batch["next", "reward"].squeeze(-1), expected)
    finally:
        x.env.close()


def test_entry_point_runs_pickplace_hsrs(tmp_path):
    job = tmp_path / "job"
    # 1 run x 2 workers, 2 epochs of 2 cycles of 1 rollout: 2 * 2 * 2 * 50 = 400 training steps
    r = train("env=pickplace", "shaping=hsrs", "runs=1", "epochs=2", "env.workers=2", "env.parallel=false",
              "agent.cycles=2", "agent.rollouts_per_cycle=1", "agent.batches=2", "agent.test_rollouts=1",
              "agent.buffer_size=1000", "agent.batch_size=64", "agent.hidden=32", "env.range_episodes=2",
              "progress=false", f"hydra.run.dir={job}")  # the authors' setting: multi-goal, HER 'future'
    assert "her: future" in (job / "config.yaml").read_text() and "goal: multi" in (job / "config.yaml").read_text()
    assert r.returncode == 0, r.stderr[-3000:]
    with (job / "epochs.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(row["epoch"]) for row in rows] == [1, 2] and {row["run"] for row in rows} == {"0"}
    for row in rows:
        assert 0.0 <= float(row["success_rate"]) <= 1.0 and 0.0 <= float(row["test_success_rate"]) <= 1.0
        assert 0.0 <= float(row["subgoals"]) <= 2.0 and "value_node2" in row
    assert int(rows[-1]["env_steps"]) == 400
    summary = json.loads((job / "summary.json").read_text())
    assert summary["method"] == "hsrs" and summary["epochs"] == 2 and summary["runs"] == 1
    assert set(summary["time_to_threshold"]) == {"0.2", "0.4", "0.6", "0.8"}
    assert summary["env_steps"] > 0 and summary["steps_per_second"] > 0
    assert "epochs: 2" in (job / "config.yaml").read_text()
    events = list((job / "tb").rglob("events.out.tfevents*"))
    assert events
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags = set()
    for e in events:
        acc = EventAccumulator(str(e))
        acc.Reload()
        tags |= set(acc.Tags()["scalars"])
    assert {"potential/value_node0", "charts/test_success_rate", "charts/success_rate"} <= tags


def test_episodes_is_rejected_for_pickplace(tmp_path):
    r = train("env=pickplace", "episodes=10", "runs=1", f"hydra.run.dir={tmp_path / 'job'}")
    assert r.returncode != 0 and "epochs" in r.stderr


def test_learned_potential_in_an_online_domain(tmp_path):
    """shaping.potential=learned works in every domain: four-rooms SARSA, values logged to TensorBoard."""
    job = tmp_path / "job"
    r = train("shaping=hsrs", "shaping.potential=learned", "shaping.eta=0.01", "runs=1", "episodes=3",
              "env.max_steps=200", "logger.log_interval=20", "progress=false", f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-3000:]
    with (job / "episodes.csv").open() as f:
        assert len(list(csv.DictReader(f))) == 10 * 3  # 10 participant series x 1 run x 3 episodes
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags = set()
    for events in (job / "tb").rglob("events.out.tfevents*"):  # scalars and hparams may sit in separate files
        acc = EventAccumulator(str(events))
        acc.Reload()
        tags |= set(acc.Tags()["scalars"])
    assert "potential/value_node0" in tags


def test_a_non_finite_loss_stops_learning_before_the_update():
    from srs_torchrl.training.checkpoint import NonFiniteError

    x = build_fetch_experiment(make(["shaping=none"]))
    try:
        trainer = OffPolicyTrainer(x, epochs=1, cycles=1, rollouts_per_cycle=1, batches=1, test_rollouts=0)
        collect(trainer, batches=1)
        with torch.no_grad():
            x.loss.value_network_params.get(("module", "net", "biases", "0")).fill_(float("nan"))
        actor_before = {k: v.clone() for k, v in x.loss.actor_network_params.items(True, True)}
        with pytest.raises(NonFiniteError, match="non-finite loss_value .* gradient step 1"):
            trainer._learn()
        for k, v in x.loss.actor_network_params.items(True, True):
            assert torch.equal(v, actor_before[k])  # nothing was stepped
    finally:
        x.env.close()


@pytest.mark.parametrize("variant, cls", [("paper", "NaivePotential"), ("authors", "NaiveTransitionPotential"),
                                          ("entry_bonus", "NaiveEntryBonus")])
def test_nrs_variant_reaches_the_fetch_shaping(variant, cls):
    """``shaping.variant`` builds its own naive potential in the Fetch trainer (it once built the paper's
    whatever the variant: two jobs of one seed, paper and authors, were identical)."""
    x = build_fetch_experiment(make(["shaping=nrs", f"shaping.variant={variant}", *SINGLE]))
    try:
        assert type(x.shaping.potential).__name__ == cls
    finally:
        x.env.close()
