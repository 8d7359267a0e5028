"""env=gym: any Gymnasium task through the real CLI, TorchRL's DQN / PPO / SAC, the generic shaping
path against hand-computed terms, clear errors, resume."""
from __future__ import annotations

import csv
import json
import signal

import pytest
import torch
import yaml
from entrypoints import start_and_stop, train

from srs_torchrl.training.domains.gym.build import GymExperiment
from srs_torchrl.training.domains.gym.env import make_gym_env
from srs_torchrl.training.domains.gym.spec import GymSpec
from srs_torchrl.training.domains.gym.subgoals import read_subgoal_yaml

QUIET = ("logger=none", "progress=false")


def rows(job):
    with (job / "episodes.csv").open() as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("args", [
    ("env=gym", "env.id=CartPole-v1", "agent=dqn", "agent.init_random_frames=20"),
    ("env=gym", "env.id=CartPole-v1", "agent=ppo", "agent.frames_per_batch=32", "agent.mini_batch_size=16"),
    ("env=gym", "env.id=Pendulum-v1", "agent=ppo", "agent.frames_per_batch=64", "agent.mini_batch_size=32",
     "env.max_steps=20"),
    ("env=gym", "env.id=Pendulum-v1", "agent=sac", "agent.init_random_frames=16", "agent.frames_per_batch=16",
     "agent.batch_size=8", "env.max_steps=20"),
], ids=["dqn", "ppo-discrete", "ppo-continuous", "sac"])
def test_each_learner_runs_through_the_cli(tmp_path, args):
    job = tmp_path / "job"
    r = train(*args, "runs=2", "episodes=3", "env.num_envs=2", "logger=tensorboard", "progress=false",
              f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-3000:]
    episodes = rows(job)
    assert [(e["run"], e["episode"]) for e in episodes] == [(str(r), str(e)) for r in range(2) for e in (1, 2, 3)]
    summary = json.loads((job / "summary.json").read_text())
    assert summary["measure"] == "return" and summary["runs"] == 2 and "asymptotic_return" in summary
    assert summary["env_steps"] == sum(summary["env_steps_per_run"]) > 0
    assert any((job / "tb").rglob("events.out.tfevents.*"))


def test_unknown_env_id_fails_before_training(tmp_path):
    job = tmp_path / "job"
    r = train("env=gym", "env.id=CartPol-v1", "agent=dqn", *QUIET, f"hydra.run.dir={job}")
    assert r.returncode == 2
    assert "env.id='CartPol-v1' is not a registered Gymnasium environment" in r.stderr
    assert "did you mean 'CartPole-v1'" in r.stderr
    assert not (job / "episodes.csv").exists() and not (job / "config.yaml").exists()


@pytest.mark.parametrize("args,match", [
    ((), "env=gym needs the Gymnasium id: env.id=<id>"),
    (("env.id=Pendulum-v1", "agent=dqn"), "agent=dqn needs a Discrete action space"),
    (("env.id=CartPole-v1", "agent=sac"), "agent=sac needs a Box action space"),
    (("env.id=CartPole-v1", "agent=dqn", "agent.target_update=sometimes"), "agent.target_update='sometimes'"),
    (("env.id=CartPole-v1", "agent=dqn", "env.wrappers=[nosuchmodule:Wrap]"), "cannot import module 'nosuchmodule'"),
])
def test_bad_choices_fail_clearly(tmp_path, args, match):
    r = train("env=gym", *args, *QUIET, f"hydra.run.dir={tmp_path / 'job'}")
    assert r.returncode == 2 and match in r.stderr, r.stderr[-2000:]


@pytest.mark.parametrize("key", ["agent.learning_rate=0.1", "env.num_env=3"])
def test_wrong_key_fails_at_compose_time(tmp_path, key):
    r = train("env=gym", "env.id=CartPole-v1", "agent=ppo", key, *QUIET, f"hydra.run.dir={tmp_path / 'job'}")
    assert r.returncode != 0 and key.split("=")[0].split(".")[1] in r.stderr


SUBGOALS = """achiever: {kind: box, indices: [0], half_widths: [0.1]}
series:
  - [[-0.5], [-0.38], [-0.3]]
"""


def hand_shaping(td, centres, hw, eta, gamma):
    """The shaping terms of a rollout ``[n, T]`` computed by hand: the count of subgoals achieved in
    order (one per step at most; the reset state may achieve the first), Phi = eta * count, F =
    gamma Phi' - Phi, Phi' = 0 at a termination."""
    n, t_len = td.batch_size
    out = torch.zeros(n, t_len)
    for i in range(n):
        def hit(k, x):
            return k < len(centres) and abs(float(x) - centres[k]) <= hw
        count = 1 if hit(0, td["observation"][i, 0, 0]) else 0
        for t in range(t_len):
            if t > 0 and bool(td["next", "done"][i, t - 1]):
                count = 1 if hit(0, td["observation"][i, t, 0]) else 0  # a reset state
            before = count
            if hit(count, td["next", "observation"][i, t, 0]):
                count += 1
            after = 0 if bool(td["next", "terminated"][i, t]) else count
            out[i, t] = gamma * eta * after - eta * before
    return out


def test_shaping_terms_through_the_generic_path_equal_hand_computed(tmp_path):
    path = tmp_path / "sg.yaml"
    path.write_text(SUBGOALS)
    series, achiever = read_subgoal_yaml(path)
    spec = GymSpec("MountainCar-v0", num_envs=3, episodes=1, learnings=1, gamma=0.9, agent={}, max_steps=25)
    shaping_cfg = dict(potential="counter", eta=2.0, terminal_potential="zero", variant="paper", learned_lr=0.1,
                       learned_init=0.0)
    x = GymExperiment(spec, None, torch.tensor([0]), series, achiever, shaping_cfg)
    assert x.shaping_for(0).state_entries == "count"  # the counter on an ordered series: subgoal_count alone
    naive = GymExperiment(spec, None, torch.tensor([0]), series, achiever, {**shaping_cfg, "potential": "naive"})
    assert naive.shaping_for(0).state_entries == "full"
    env = make_gym_env(spec, seed=3, shaping=x.shaping_for(0))
    actions = torch.tensor([2] * 18 + [0] * 12 + [2] * 30)  # push right, back, right: crosses two truncations

    steps = iter(actions.tolist())

    def scripted(td):
        td["action"] = torch.full(td.batch_size, next(steps), dtype=torch.long)
        return td
    td = env.rollout(60, scripted, break_when_any_done=False)
    got = td["next", "reward"].squeeze(-1) - td["next", "env_reward"].squeeze(-1)
    want = hand_shaping(td, [-0.5, -0.38, -0.3], 0.1, 2.0, 0.9)
    assert torch.allclose(got, want, atol=1e-5), (got - want).abs().max()
    counts = td["next", "subgoal_count"].squeeze(-1)
    assert int(counts.max()) >= 2 and bool((td["next", "truncated"]).any())  # the path is exercised
    assert "subgoal_node" not in td["next"].keys() and "subgoal_potential" not in td["next"].keys()


def test_shaping_through_the_cli(tmp_path):
    path = tmp_path / "sg.yaml"
    path.write_text(SUBGOALS)
    job = tmp_path / "job"
    r = train("env=gym", "env.id=MountainCar-v0", "agent=dqn", "shaping=hsrs", f"shaping.subgoals={path}",
              "env.max_steps=30", "runs=2", "episodes=2", "env.num_envs=2", "agent.init_random_frames=16", *QUIET,
              f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-3000:]
    episodes = rows(job)
    assert all(int(e["subgoals"]) >= 1 for e in episodes)  # the start region is subgoal 1
    assert any(e["shaped_return"] != e["env_return"] for e in episodes)
    assert (job / "subgoals.yaml").is_file()


def test_shipped_subgoals_are_refused_for_a_new_task(tmp_path):
    r = train("env=gym", "env.id=MountainCar-v0", "agent=dqn", "shaping=hsrs", *QUIET,
              f"hydra.run.dir={tmp_path / 'job'}")
    assert r.returncode == 2 and "env=gym has no shipped or generated human subgoals for MountainCar-v0" in r.stderr


def test_a_presets_shipped_subgoals_by_name(tmp_path):
    """env=doorkey names its files: shaping=hsrs (subgoals=human) trains with the key/door/goal series,
    shaping=rsrs (subgoals=random) gets the 10 random series; a preset naming a missing file fails."""
    pytest.importorskip("minigrid")
    from hydra import compose, initialize_config_dir

    from srs_torchrl.config import register_configs
    from srs_torchrl.config_dir import CONF_DIR
    from srs_torchrl.training.domains.gym.subgoals import gym_subgoals

    job = tmp_path / "job"
    r = train("env=doorkey", "shaping=hsrs", "runs=1", "episodes=2", "env.num_envs=2", "agent.frames_per_batch=64",
              *QUIET, f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-3000:]
    written = yaml.safe_load((job / "subgoals.yaml").read_text())
    assert written["names"] == [["key", "door", "goal"]] and written["source"].endswith("human_subgoals.yaml")
    assert [p["predicate"].split(":")[1] for p in written["predicates"]] == ["has_key", "door_open", "at_goal"]
    register_configs()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        rsrs = compose("config", ["env=doorkey", "shaping=rsrs", "runs=1"])
        bad = compose("config", ["env=doorkey", "shaping=hsrs", "env.subgoal_files.human=data/doorkey/nope.yaml"])
    assert gym_subgoals(rsrs).series.num_series == 10
    with pytest.raises(ValueError, match="env.subgoal_files.human='data/doorkey/nope.yaml': no such file"):
        gym_subgoals(bad)


@pytest.mark.parametrize("content,match", [
    ("series: []\n", "non-empty list of series"),
    ("achiever: {kind: box, indices: [0, 1], half_widths: [0.1, 0.1]}\nseries: [[[0.1]]]\n", "another size"),
    ("achiever: {kind: ball}\nseries: [[[0.1]]]\n", "achiever"),
])
def test_bad_stopgap_subgoal_file(tmp_path, content, match):
    path = tmp_path / "bad.yaml"
    path.write_text(content)
    with pytest.raises(ValueError, match=match):
        read_subgoal_yaml(path)


TINY_RESUME = ("env=gym", "env.id=CartPole-v1", "agent=dqn", "agent.init_random_frames=20", "runs=3", "episodes=40",
               "env.num_envs=2", "seed=5", *QUIET)


def test_resume_after_ctrl_c_gives_the_uninterrupted_outputs(tmp_path):
    ref = tmp_path / "ref"
    assert train(*TINY_RESUME, f"hydra.run.dir={ref}").returncode == 0
    job = tmp_path / "job"
    p = start_and_stop(job, signal.SIGINT, *TINY_RESUME, "checkpoint_interval_s=0.2", after_s=0.0)
    assert p.returncode == 130, p.communicate()[1][-2000:] if p.stderr else p.returncode
    assert (job / "summary_partial.json").is_file() and not (job / "summary.json").exists()
    r = train(*TINY_RESUME, "checkpoint_interval_s=0.2", f"resume={job}", f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-3000:]
    assert (job / "episodes.csv").read_text() == (ref / "episodes.csv").read_text()


@pytest.mark.parametrize("overrides", [
    ["env=gym", "env.id=CartPole-v1"], ["env=gym", "env.id=CartPole-v1", "agent=dqn"], ["env=cartpole"],
    ["env=doorkey"], ["env=doorkey", "agent=dqn"], ["env=doorkey", "agent=doorkey_dqn"], ["env=mountaincar_continuous"],
    ["env=gym", "env.id=Pendulum-v1", "agent=sac", "+env.kwargs.g=9.81"],
    ["env=gym", "env.id=MountainCar-v0", "agent=dqn", "shaping=nrs", "shaping.subgoals=x.yaml"],
])
def test_presets_compose(overrides):
    from hydra import compose, initialize_config_dir

    from srs_torchrl.config import register_configs
    from srs_torchrl.config_dir import CONF_DIR

    register_configs()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    assert cfg.env.name == "gym" and cfg.agent.name in ("dqn", "ppo", "sac")
    assert cfg.runs == cfg.env.runs and cfg.episodes == cfg.env.episodes
    if "shaping=nrs" not in overrides:
        assert cfg.shaping.name == "none"  # a new task has no shipped subgoals


def test_dqn_learns_cartpole(tmp_path):
    """DQN (RL Zoo's CartPole values, conf/agent/cartpole.yaml) past a mean return of 75 over its last
    20 episodes (a uniformly random policy: about 22), one run of 8 copies for 200 episodes (RL Zoo's
    budget is 50k frames; this is about 10-20k). On 2026-12-17 (2-core AMD EPYC, two other jobs running,
    load 2.5) seeds 1-4 gave 91.85, 121.5, 218.1 and 97.75 in 26-34 s each, the whole CLI job included:
    in the default suite. (The earlier preset, Double DQN with a copy every 6 gradient steps, gave 403.3
    at seed 1 in 250-450 s: it learned more and ran longer episodes.)"""
    job = tmp_path / "job"
    r = train("env=cartpole", "runs=1", "episodes=200", "seed=1", *QUIET, f"hydra.run.dir={job}", timeout=1200)
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.loads((job / "summary.json").read_text())
    assert s["asymptotic_return"]["mean"] > 75, s["asymptotic_return"]


@pytest.mark.slow
def test_sac_learns_pendulum(tmp_path):
    """SAC (TorchRL's SACLoss, agent=sac) swings Pendulum-v1 up: a mean return above -600 over episodes
    21-30 (a random policy: about -1200; solved: about -150). RL Zoo's Pendulum SAC (lr 1e-3, 2e4
    frames) with smaller networks ([64, 64]), 1000 random frames and a batch of 200 frames per
    collection, for speed. Seed 1 on 2026-12-17 (load 2.5): -1000 to -1800 for 15 episodes, then
    -10 to -370 from episode 17 (one -1199 at 28); 60 episodes in 205 s, so 30 take 100-150 s: slow."""
    job = tmp_path / "job"
    r = train("env=gym", "env.id=Pendulum-v1", "agent=sac", "agent.lr=1e-3", "agent.hidden=[64,64]",
              "agent.init_random_frames=1000", "agent.frames_per_batch=200", "env.num_envs=1", "runs=1",
              "episodes=30", "seed=1", "env.metrics.asymptotic_window=10", *QUIET, f"hydra.run.dir={job}",
              timeout=1200)
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.loads((job / "summary.json").read_text())
    assert s["asymptotic_return"]["mean"] > -600, s["asymptotic_return"]


@pytest.mark.slow
def test_ppo_learns_doorkey(tmp_path):
    pytest.importorskip("minigrid")
    job = tmp_path / "job"
    r = train("env=doorkey", "runs=1", "episodes=600", *QUIET, f"hydra.run.dir={job}", timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.loads((job / "summary.json").read_text())
    assert s["asymptotic_success"]["mean"] > 0.5, s["asymptotic_success"]


def test_nan_stop(tmp_path):
    job = tmp_path / "job"
    r = train("env=gym", "env.id=CartPole-v1", "agent=dqn", "agent.init_random_frames=20", "agent.lr=1e30",
              "runs=1", "episodes=50", "env.num_envs=2", *QUIET, f"hydra.run.dir={job}")
    assert r.returncode == 2 and "non-finite" in r.stderr and "the learner diverged" in r.stderr, r.stderr[-2000:]
    assert not (job / "summary.json").exists()


def test_documented_subgoal_files_through_the_cli(tmp_path):
    """The subgoal-file format of ``docs/subgoal_files.md`` (regions; DoorKey's predicates) in env=gym."""
    path = tmp_path / "sf.yaml"
    path.write_text("subgoals:\n  - {name: start, kind: box, indices: [0], low: [-0.6], high: [-0.4]}\n"
                    "  - {name: right, kind: box, indices: [0], low: [-0.38], high: [0.6]}\n")
    job = tmp_path / "job"
    r = train("env=gym", "env.id=MountainCar-v0", "agent=dqn", "shaping=hsrs", f"shaping.subgoals={path}",
              "env.max_steps=30", "runs=2", "episodes=2", "env.num_envs=2", "agent.init_random_frames=16", *QUIET,
              f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-3000:]
    assert all(int(e["subgoals"]) >= 1 for e in rows(job))
    bad = tmp_path / "bad.yaml"
    bad.write_text("subgoals:\n  - {name: far, kind: box, indices: [5], low: [0.0], high: [1.0]}\n")
    r = train("env=gym", "env.id=MountainCar-v0", "agent=dqn", "shaping=hsrs", f"shaping.subgoals={bad}", *QUIET,
              f"hydra.run.dir={tmp_path / 'bad'}")
    assert r.returncode == 2 and "far" in r.stderr, r.stderr[-2000:]
    pytest.importorskip("minigrid")
    from srs_torchrl.envs.minigrid_predicates import __file__ as _  # noqa: F401  (the shipped predicates)

    job = tmp_path / "doorkey"
    r = train("env=doorkey", "shaping=hsrs", "shaping.subgoals=srs_torchrl/data/doorkey/human_subgoals.yaml",
              "runs=1", "episodes=3", "env.num_envs=2", "agent.frames_per_batch=64", *QUIET, f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-3000:]
    assert len(rows(job)) == 3
