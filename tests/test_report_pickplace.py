"""The report on epoch jobs (pick-and-place): success-rate tables from the jobs' epochs.csv."""
from __future__ import annotations

import csv
import shutil

import numpy as np
import pytest
from entrypoints import run_ok

pytest.importorskip("gymnasium_robotics")

TINY = ["runs=2", "epochs=3", "env.workers=1", "env.parallel=false", "agent.cycles=1", "agent.rollouts_per_cycle=1",
        "agent.batches=1", "agent.test_rollouts=1", "agent.buffer_size=1000", "agent.batch_size=32",
        "agent.hidden=16", "env.range_episodes=2", "env.metrics.asymptotic_window=2", "progress=false",
        "logger=none"]


@pytest.fixture(scope="module")
def pickplace_sweep(tmp_path_factory):
    sweep = tmp_path_factory.mktemp("pp_sweep")
    run_ok("srs_torchrl.train", "experiment=paper_pickplace", *TINY, f"hydra.sweep.dir={sweep}")
    return sweep


def rewrite_rates(job, rates):
    """Replaces the job's test success rates by ``rates[run][epoch]`` (known numbers to check)."""
    path = job / "epochs.csv"
    rows = list(csv.DictReader(path.open()))
    for row in rows:
        row["test_success_rate"] = str(rates[int(row["run"])][int(row["epoch"]) - 1])
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def test_report_reads_epoch_jobs_with_the_papers_success_tables(pickplace_sweep, tmp_path):
    sweep = tmp_path / "sweep"
    shutil.copytree(pickplace_sweep, sweep)
    jobs = {d.name.split("_")[2]: d for d in sweep.iterdir() if (d / "epochs.csv").is_file()}
    assert set(jobs) == {"none", "hsrs", "rsrs", "nrs"}  # the preset's four methods
    # DDPG: run 0 reaches 0.2 at epoch 2 and 0.4 at 3; run 1 reaches 0.2 at 1 and never 0.4
    rewrite_rates(jobs["none"], [[0.0, 0.3, 0.5], [0.2, 0.1, 0.3]])
    rewrite_rates(jobs["hsrs"], [[0.9, 0.9, 1.0], [0.0, 0.0, 0.0]])
    out = tmp_path / "report"
    r = run_ok("srs_torchrl.report", str(sweep), "--out", str(out))
    assert "## pickplace" in r.stdout and "test success rate" in r.stdout and "DDPG" in r.stdout
    for f in ("report.md", "time_to_threshold.csv", "asymptotic.csv", "tests.csv", "learning_curves_pickplace.png",
              "kaplan_meier_pickplace.png"):
        assert (out / f).is_file(), f
    ttt = {(c["method"], c["threshold"]): c for c in csv.DictReader((out / "time_to_threshold.csv").open())}
    assert float(ttt["DDPG", "0.2"]["mean"]) == pytest.approx(1.5)  # epochs 2 and 1
    assert float(ttt["DDPG", "0.2"]["sd"]) == pytest.approx(np.std([2, 1], ddof=1))
    assert float(ttt["DDPG", "0.4"]["mean"]) == 3.0 and ttt["DDPG", "0.4"]["never_reached"] == "1"
    assert ttt["DDPG", "0.8"]["never_reached"] == "2" and ttt["DDPG", "0.8"]["mean"] in ("", "nan")
    assert float(ttt["HSRS", "0.8"]["mean"]) == 1.0 and ttt["HSRS", "0.8"]["never_reached"] == "1"
    # the paper's convention: a run that never reaches a threshold counts as the budget (3 epochs here)
    assert float(ttt["DDPG", "0.4"]["mean_capped"]) == pytest.approx(np.mean([3, 3]))
    assert float(ttt["HSRS", "0.8"]["mean_capped"]) == pytest.approx(np.mean([1, 3]))
    assert float(ttt["HSRS", "0.8"]["sd_capped"]) == pytest.approx(np.std([1, 3], ddof=1))
    # the comparison table is the capped one (with the never-reaching count), the reached-only one labelled
    assert "never reached the threshold counted as the budget (3 epochs)" in r.stdout
    assert "| 3.00 (0.00) [1] | 56.60 (37.50) |" in r.stdout and "Sample: only the runs that reached" in r.stdout
    # the paper's numbers (Table: pick and place) beside ours
    assert float(ttt["DDPG", "0.2"]["paper_mean"]) == 28.2 and float(ttt["HSRS", "0.8"]["paper_mean"]) == 156
    asym = {c["method"]: c for c in csv.DictReader((out / "asymptotic.csv").open())}
    # window 2 of 3 epochs: DDPG runs (0.3 + 0.5) / 2 and (0.1 + 0.3) / 2
    assert float(asym["DDPG"]["mean"]) == pytest.approx(np.mean([0.4, 0.2]))
    assert float(asym["HSRS"]["mean"]) == pytest.approx(np.mean([0.95, 0.0]))
    assert asym["DDPG"]["window"] == "epochs 2-3" and float(asym["HSRS"]["paper_mean"]) == 0.73


def test_report_cells_match_the_jobs_own_summaries(pickplace_sweep, tmp_path):
    """Unmodified jobs: the report's numbers are those of each job's summary.json (same rule)."""
    import json

    out = tmp_path / "report"
    run_ok("srs_torchrl.report", str(pickplace_sweep), "--out", str(out), "--no-figures")
    ttt = {(c["method"], c["threshold"]): c for c in csv.DictReader((out / "time_to_threshold.csv").open())}
    names = {"none": "DDPG", "hsrs": "HSRS", "rsrs": "RSRS", "nrs": "NRS"}
    for job in pickplace_sweep.iterdir():
        if not (job / "summary.json").is_file():
            continue
        summary = json.loads((job / "summary.json").read_text())
        method = names[job.name.split("_")[2]]
        for thr, t in summary["time_to_threshold"].items():
            cell = ttt[method, thr]
            assert int(cell["never_reached"]) == t["never_reached"] and int(cell["runs"]) == summary["runs"]
            if t["mean"] is not None:
                assert float(cell["mean"]) == pytest.approx(t["mean"])



def test_a_job_without_hindsight_replay_is_its_own_condition(pickplace_sweep, tmp_path):
    """The paper's DDPG row is DDPG + HER: a job with agent.her=none is reported beside it, not pooled."""
    sweep = tmp_path / "sweep"
    shutil.copytree(pickplace_sweep, sweep)
    none = next(d for d in sweep.iterdir() if d.name.split("_")[2:3] == ["none"])
    noher = sweep / "noher_job"
    shutil.copytree(none, noher)
    text = (noher / "config.yaml").read_text()
    assert "her: future" in text
    (noher / "config.yaml").write_text(text.replace("her: future", "her: none"))
    out = tmp_path / "report"
    run_ok("srs_torchrl.report", str(sweep), "--out", str(out), "--no-figures")
    asym = {c["method"]: c for c in csv.DictReader((out / "asymptotic.csv").open())}
    assert {"DDPG", "DDPG (no HER)"} <= set(asym)
    assert asym["DDPG"]["paper_mean"] not in ("", "nan") and asym["DDPG (no HER)"]["paper_mean"] in ("", "nan")


def test_the_single_goal_presets_run_on_a_tiny_budget(tmp_path):
    """experiment=pickplace_single_goal and experiment=fetchreach_single_goal (epoch budgets, no HER).
    One job each: a command-line sweep over presets composes its first config without them."""
    for preset in ("pickplace_single_goal", "fetchreach_single_goal"):
        job = tmp_path / preset
        run_ok("srs_torchrl.train", f"experiment={preset}", *TINY, f"hydra.run.dir={job}")
        text = (job / "config.yaml").read_text()
        assert (job / "summary.json").is_file() and "goal: single" in text and "her: none" in text


def test_paper_pickplace_runs_through_the_submitit_local_launcher(tmp_path):
    """The full study's command with Hydra's submitit launcher (a real local executor: one task
    process per job), at a tiny budget and two of the four methods: both jobs finish and the report
    reads them, as it would a Slurm sweep's folder."""
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    sweep = tmp_path / "sweep"
    run_ok("srs_torchrl.train", "experiment=paper_pickplace", "shaping=none,hsrs", "hydra/launcher=submitit_local",
           "hydra.launcher.timeout_min=10", *TINY, f"hydra.sweep.dir={sweep}")
    jobs = sorted(d.name.split("_")[2] for d in sweep.iterdir() if (d / "epochs.csv").is_file())
    assert jobs == ["hsrs", "none"]
    assert len(list((sweep / ".submitit").glob("*/*_result.pkl"))) == 2  # run by submitit's executor
    r = run_ok("srs_torchrl.report", str(sweep), "--out", str(tmp_path / "report"))
    assert "## pickplace" in r.stdout and "HSRS" in r.stdout


def test_the_folded_presets_run_at_their_configuration(tmp_path):
    """experiment=fetchpush_folded (one job) and experiment=pickplace_folded (the four methods), on a
    tiny budget but with the presets' batch of 2048 and one episode per worker and cycle."""
    import yaml

    tiny = [t for t in TINY if not t.startswith(("env.workers", "agent.batch_size"))]
    job = tmp_path / "push"
    run_ok("srs_torchrl.train", "experiment=fetchpush_folded", *tiny, "env.workers=2", f"hydra.run.dir={job}")
    cfg = yaml.safe_load((job / "config.yaml").read_text())
    assert (job / "summary.json").is_file() and cfg["env"]["gym_id"] == "FetchPush-v4"
    assert cfg["agent"]["batch_size"] == 2048 and cfg["agent"]["her"] == "future" and cfg["shaping"]["name"] == "none"
    sweep = tmp_path / "sweep"
    run_ok("srs_torchrl.train", "experiment=pickplace_folded", *tiny, "env.workers=2", f"hydra.sweep.dir={sweep}")

    jobs = {d.name.split("_")[2]: yaml.safe_load((d / "config.yaml").read_text())
            for d in sweep.iterdir() if (d / "epochs.csv").is_file()}
    assert set(jobs) == {"none", "hsrs", "rsrs", "nrs"}
    for cfg in jobs.values():
        assert cfg["agent"]["batch_size"] == 2048 and cfg["agent"]["her"] == "future"
        assert cfg["agent"]["rollouts_per_cycle"] == 1 and cfg["env"]["parallel"] is False
