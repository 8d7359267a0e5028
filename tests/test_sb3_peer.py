"""The SB3 peer of the Fetch learner (benchmarks/sb3_her_fetch.py) and the figure beside our jobs
(benchmarks/peer_curves.py), at a tiny budget; skipped without stable-baselines3."""
import csv
import importlib.util
import json
from pathlib import Path

import pytest
from entrypoints import run_ok

pytest.importorskip("stable_baselines3")
pytest.importorskip("gymnasium_robotics")

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"


def _load(name):
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_sb3_peer_keeps_our_epoch_structure_and_the_figure_draws_both(tmp_path, capsys):
    sb3 = _load("sb3_her_fetch")
    out = tmp_path / "sb3"
    model = sb3.main(["--out", str(out), "--epochs", "2", "--cycles", "2", "--n-envs", "2", "--batch-size", "16",
                      "--batches", "3", "--test-rollouts", "1", "--buffer-size", "1000", "--seed", "4"])
    rows = list(csv.DictReader((out / "sb3_epochs.csv").open()))
    assert [int(r["train_env_steps"]) for r in rows] == [200, 400]  # 2 cycles x 50 steps x 2 envs per epoch
    assert all(0.0 <= float(r["test_success_rate"]) <= 1.0 for r in rows)
    # gradient steps after every cycle, the first included, as ours: 4 cycles x 3 batches
    assert model._n_updates == 12
    assert model.replay_buffer.size() * 2 == 400  # every env's transitions stored (rows x envs)
    assert model.replay_buffer.n_sampled_goal == 4 and model.batch_size == 16 and model.tau == 0.05

    job = tmp_path / "ours"
    run_ok("srs_torchrl.train", "env=fetchpush", "seed=4", "runs=1", "epochs=2", "env.workers=2", "agent.cycles=2",
           "agent.batches=3", "agent.test_rollouts=1", "agent.buffer_size=1000", "agent.batch_size=16",
           "agent.hidden=16", "progress=false", "logger=none", f"hydra.run.dir={job}")
    fig = tmp_path / "fig" / "curves.png"
    _load("peer_curves").main(["--ours", str(job), "--sb3", str(out), "--out", str(fig)])
    assert fig.is_file() and fig.stat().st_size > 1000
    points = list(csv.DictReader(fig.with_suffix(".csv").open()))
    ours = [p for p in points if p["source"] == "srs_torchrl"]
    assert [int(p["train_env_steps"]) for p in ours] == [200, 400]  # the same axis as SB3's
    assert {p["source"] for p in points} == {"srs_torchrl", "sb3"} and json.loads((out / "sb3_config.json").read_text())
    _load("peer_curves").main(["--ours", str(job), "--sb3", str(out), "--out", str(fig), "--mean", "--stats"])
    assert fig.is_file()
    printed = capsys.readouterr().out
    mean_ours = sum(float(p["test_success_rate"]) for p in ours if p["epoch"] == "1")  # one run: its own rate
    assert f"srs_torchrl (1 runs): {mean_ours:.2f} (0.00)" in printed and "sb3 (1 runs):" in printed
