"""The two on-policy engines: byte-identical episodes on CPU (the fused engine on its torch and
its numba kernel), the fused engine's refusals, and the structure that keeps a long job's memory flat."""
from __future__ import annotations

import pytest
from hydra import compose, initialize_config_dir

from srs_torchrl.config import register_configs
from srs_torchrl.config_dir import CONF_DIR
from srs_torchrl.training.builders import build_experiment
from srs_torchrl.training.domains.fourrooms.engine import FusedSARSAEngine
from srs_torchrl.training.engines import CollectorEngine, collector_carrier
from srs_torchrl.training.runner import make_engine, run_job

register_configs()


def config(tmp_path, *overrides):
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        return compose("config", overrides=[f"output_dir={tmp_path}", "progress=false", "logger=none", *overrides])


def episodes_csv(tmp_path, name, *overrides) -> bytes:
    cfg = config(tmp_path / name, *overrides)
    run_job(cfg)
    return (tmp_path / name / "episodes.csv").read_bytes()


# A goal near the start and subgoals on the way, so that episodes end both ways (goal and time
# limit), subgoals are hit, and runs finish their budgets at different steps (the fused engine
# drops finished runs from its batch).
EPISODES = 6  # the batch runs until its slowest run ends: at most EPISODES x 150 steps
NEAR = ["env.goal=40", "env.max_steps=150", "runs=3", f"episodes={EPISODES}", "env.slip=0.3333333333333333"]  # slip on


@pytest.mark.parametrize("method", ["hsrs", "nrs", "rsrs", "none", "nrs shaping.variant=authors"])
def test_fused_and_collector_write_byte_identical_episodes(tmp_path, method):
    overrides = [*NEAR, f"shaping={method.split()[0]}", *method.split()[1:]]
    fused = episodes_csv(tmp_path, "fused", *overrides, "engine=fused", "kernel=torch")
    collector = episodes_csv(tmp_path, "collector", *overrides, "engine=collector")
    assert fused == collector
    assert episodes_csv(tmp_path, "numba", *overrides, "engine=fused", "kernel=numba") == collector
    rows = [r.split(",") for r in fused.decode().splitlines()[1:]]
    assert {r[4] for r in rows} == {"0", "1"}  # terminated and truncated episodes
    steps = {}
    for r in rows:
        steps[r[0]] = steps.get(r[0], 0) + int(r[3])
    assert len(set(steps.values())) > 1  # runs needed different numbers of steps for their budget
    if method != "none":
        assert any(r[7] != "0" for r in rows)


@pytest.mark.parametrize("method", ["hsrs", "nrs"])
def test_identical_with_a_subgoal_at_the_start_state(tmp_path, method):
    """Issue 15, part 4: the series [0, 1] starts at the start state 0. Both engines credit
    subgoal 0 at every reset (so every episode logs at least one subgoal) and start Phi there."""
    sg = tmp_path / "start.csv"
    sg.write_text("series,order,state\n1,1,0\n1,2,1\n")
    overrides = [*NEAR, f"shaping={method}", f"shaping.subgoals={sg}"]
    fused = episodes_csv(tmp_path, "fused", *overrides, "engine=fused", "kernel=torch")
    assert fused == episodes_csv(tmp_path, "collector", *overrides, "engine=collector")
    assert fused == episodes_csv(tmp_path, "numba", *overrides, "engine=fused", "kernel=numba")
    rows = [r.split(",") for r in fused.decode().splitlines()[1:]]
    assert len(rows) == 3 * EPISODES and all(int(r[7]) >= 1 for r in rows)
    assert any(r[7] == "2" for r in rows)  # subgoal 1 counts when reached


def test_pinball_identical_with_a_subgoal_at_the_start(tmp_path):
    sg = tmp_path / "start.csv"  # the ball starts at (0.2, 0.9): subgoal 1 is achieved at every reset
    sg.write_text("series,order,x,y,radius\n1,1,0.2,0.9,0.04\n1,2,0.5,0.5,0.1\n")
    common = ["env=pinball", "runs=2", "episodes=3", "shaping=hsrs", f"shaping.subgoals={sg}", "env.map=empty",
              "env.max_steps=700"]
    fused = episodes_csv(tmp_path, "fused", *common, "engine=fused", "kernel=torch")  # numba: same in distribution
    assert fused == episodes_csv(tmp_path, "collector", *common, "engine=collector")
    rows = [r.split(",") for r in fused.decode().splitlines()[1:]]
    assert len(rows) == 2 * 3 and all(int(r[7]) >= 1 for r in rows)


def test_identical_with_slip_off_and_the_expected_target(tmp_path):
    overrides = [*NEAR, "env.slip=0", "agent.target=expected", "agent.lr=0.25", "shaping.eta=0.1"]
    assert episodes_csv(tmp_path, "f", *overrides, "engine=fused", "kernel=torch") == episodes_csv(
        tmp_path, "c", *overrides, "engine=collector")


def test_auto_picks_fused_for_fourrooms_and_collector_where_fused_cannot(tmp_path):
    x = build_experiment(config(tmp_path, "runs=1", "episodes=2"))
    assert isinstance(make_engine(config(tmp_path, "runs=1", "episodes=2"), x), FusedSARSAEngine)
    cfg = config(tmp_path, "runs=1", "episodes=2", "agent.target=fresh")
    assert isinstance(make_engine(cfg, build_experiment(cfg)), CollectorEngine)


def test_engine_fused_refuses_what_it_does_not_implement(tmp_path):
    cfg = config(tmp_path, "runs=1", "episodes=2", "agent.target=fresh", "engine=fused")
    with pytest.raises(ValueError, match="engine=fused cannot run this job: agent.target='fresh'.*engine=collector"):
        run_job(cfg)
    assert not (tmp_path / "config.yaml").exists() or not (tmp_path / "episodes.csv").exists()


def test_the_collector_carrier_accessor_still_finds_the_private_state(tmp_path):
    """Fails loudly when a TorchRL upgrade moves the Collector's carried tensordict."""
    cfg = config(tmp_path, "runs=1", "episodes=1")
    x = build_experiment(cfg)
    from torchrl.collectors import Collector

    c = Collector(x.env, x.policy, frames_per_batch=10, total_frames=-1)
    carrier = collector_carrier(c)
    assert "observation" in carrier.keys() and carrier.batch_size == x.env.batch_size
    c.shutdown()


@pytest.mark.parametrize("engine", ["fused kernel=numba", "fused kernel=torch", "collector"])
def test_the_episode_log_is_preallocated_and_nothing_grows_per_step(tmp_path, engine):
    """Memory is flat by construction: the log's tensors are allocated once ([runs, episodes]) and
    written in place, and the engine holds no list that grows with the steps."""
    name, *kernel = engine.split()
    cfg = config(tmp_path, *NEAR, f"engine={name}", *kernel, "logger=tensorboard")
    x = build_experiment(cfg)
    from srs_torchrl.training.runner import make_logger

    e = make_engine(cfg, x, make_logger(cfg, tmp_path))
    before = {k: v.data_ptr() for k, v in e.episode_log.data.items()}
    assert all(v.shape == (30, EPISODES) for v in e.episode_log.data.values())
    sizes = []

    def growing(obj):
        return {k: len(v) for k, v in vars(obj).items() if isinstance(v, (list, dict))}

    iterate = e._iterate

    def spy():
        done = iterate()
        sizes.append(growing(e))
        return done

    e._iterate = spy
    e.run()
    assert {k: v.data_ptr() for k, v in e.episode_log.data.items()} == before
    assert e.episode_log.num_rows == 30 * EPISODES and len(sizes) > 10  # (kernel=numba: blocks of 64 steps)
    assert sizes[10] == sizes[-1]  # no container attribute grows with the steps


# The pinball engines' step-by-step agreement (parameters and episodes): tests/test_engine_stepwise.py.


def test_pinball_auto_is_fused_on_one_start_and_collector_on_several(tmp_path):
    from srs_torchrl.training.domains.pinball.engine import FusedActorCriticEngine

    cfg = config(tmp_path, "env=pinball", "runs=1", "episodes=1")
    assert isinstance(make_engine(cfg, build_experiment(cfg)), FusedActorCriticEngine)
    many = tmp_path / "two_starts.cfg"
    many.write_text("ball 0.02\ntarget 0.9 0.2 0.04\nstart 0.2 0.9 0.3 0.9\n")
    cfg = config(tmp_path, "env=pinball", "runs=1", "episodes=1", f"env.map={many}", "shaping=none")
    assert isinstance(make_engine(cfg, build_experiment(cfg)), CollectorEngine)
