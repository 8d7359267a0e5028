"""The NaN stop: it watches the learner's parameters (not only rewards and TD errors) on every
engine, and says what to try (issue 21).

Before: a pinball actor whose weights overflowed to inf finished "normally" and wrote plausible
episodes, and a SARSA update that overflowed float32 while its TD error was finite left inf in
the Q table, on all three engines.
"""
from __future__ import annotations

import pytest
import torch
from hydra import compose, initialize_config_dir

from srs_torchrl.config import register_configs
from srs_torchrl.config_dir import CONF_DIR
from srs_torchrl.training.checkpoint import NonFiniteError
from srs_torchrl.training.builders import build_experiment
from srs_torchrl.training.runner import make_engine, run_job

register_configs()
ENGINES = [["engine=collector"], ["engine=fused", "kernel=torch"], ["engine=fused", "kernel=numba"]]
IDS = ["collector", "fused-torch", "fused-numba"]


def job(tmp_path, *overrides):
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[f"output_dir={tmp_path}", "progress=false", "logger=none", *overrides])
    return cfg


@pytest.mark.parametrize("engine", ENGINES, ids=IDS)
def test_an_actor_whose_weights_overflow_stops_with_a_hint(tmp_path, engine):
    # The critic is frozen (V = 0), so every TD error is the finite reward -1 or -5; the actor's
    # step (lr 1e38 times it) overflows float32 at once.
    cfg = job(tmp_path, "env=pinball", "experiment=paper_text_pinball", "shaping=none", "runs=2", "episodes=1",
              "env.map=empty", "env.max_steps=200", "agent.variant=advantage", "agent.actor_lr=1e38",
              "agent.critic_lr=0", *engine)
    with pytest.raises(NonFiniteError) as e:
        run_job(cfg)
    text = str(e.value)
    assert "actor logits" in text or "learner parameter" in text, text
    assert "agent.normalize_step=true" in text and "agent.actor_lr=1e+38" in text, text
    assert not (tmp_path / "summary.json").exists()


@pytest.mark.parametrize("engine", ENGINES, ids=IDS)
def test_a_q_table_update_that_overflows_stops_while_the_td_error_is_finite(tmp_path, engine):
    cfg = job(tmp_path, "env.goal=40", "env.max_steps=150", "runs=2", "episodes=6", "agent.lr=1e38", *engine)
    with pytest.raises(NonFiniteError) as e:
        run_job(cfg)
    text = str(e.value)
    assert "Q value after the update" in text or "learner parameter" in text, text
    assert "a smaller step size (agent.lr=1e+38" in text and "shaping.eta (now 0.1)" in text, text


def test_the_paper_text_learner_names_the_normalisation_and_the_authors_rewards(tmp_path):
    from srs_torchrl.training.divergence import divergence_hint

    hint = divergence_hint(job(tmp_path, "env=pinball", "experiment=paper_text_pinball"))
    assert "agent.normalize_step=true" in hint and "agent.lr=0.01" in hint and "env.reward_mode=goal_only" in hint
    default = divergence_hint(job(tmp_path, "env=pinball"))
    assert "normalize_step" not in default and "agent.lr=0.001" in default


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_default_learner_on_the_hard_map_stays_finite(tmp_path, seed):
    """`env=pinball env.map=hard shaping=none` (the command `collect export` prints for a pinball
    study) diverged at seed 0 with the paper's text learner. The default learner (the authors':
    normalised steps, +10000 only) learns nothing before the target is first reached, so the hard
    map is run as it is and with its target moved near the start, where the +10000 arrives."""
    from test_engine_stepwise import near_target_map

    for map_name in ("hard", near_target_map(tmp_path, "hard")):
        cfg = job(tmp_path / str(len(map_name)), "env=pinball", f"env.map={map_name}", "shaping=none", "runs=3",
                  "episodes=2", "env.max_steps=400", f"seed={seed}")
        torch.manual_seed(seed)
        x = build_experiment(cfg)
        engine = make_engine(cfg, x)
        engine.run()  # its end-of-job check raises on a non-finite parameter
        weights = [p.detach() for p in x.loss.parameters()]
        assert weights and all(bool(torch.isfinite(w).all()) for w in weights)
    assert bool(engine.episode_log.data["terminated"].any()) and all(float(w.abs().max()) > 0 for w in weights)
