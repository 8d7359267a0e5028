"""The report: statistics against hand computations, and every table cell from the runs' files."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
import torch
from entrypoints import run_module, run_ok

from srs_torchrl.metrics import moving_average, time_to_threshold
from srs_torchrl.metrics.statistics import kaplan_meier, logrank_tests, one_way_anova, pairwise_t_tests
from srs_torchrl.train import CONF_DIR


# -- statistics by hand ---------------------------------------------------------------------
def test_anova_by_hand():
    groups = {"a": [1.0, 2.0, 3.0], "b": [4.0, 5.0, 6.0], "c": [7.0, 8.0, 12.0]}
    x = [np.array(v) for v in groups.values()]
    grand = np.concatenate(x).mean()
    ssb = sum(len(g) * (g.mean() - grand) ** 2 for g in x)
    ssw = sum(((g - g.mean()) ** 2).sum() for g in x)
    F = (ssb / 2) / (ssw / 6)
    r = one_way_anova(groups)
    assert r["F"] == pytest.approx(F)
    from scipy.stats import f as fdist

    assert r["p"] == pytest.approx(fdist.sf(F, 2, 6))


def test_t_tests_and_holm_by_hand():
    groups = {"a": [1.0, 2.0, 3.0], "b": [4.0, 5.0, 6.0], "c": [1.0, 2.0, 4.0]}
    rows = pairwise_t_tests(groups, correction="holm")
    # a vs b: diff -3, pooled variance 1, se = sqrt(2/3)
    assert rows[0]["t"] == pytest.approx(-3 / math.sqrt(2 / 3))
    raw = [r["p"] for r in rows]
    order = np.argsort(raw)
    # Holm: p_(i) * (m - i + 1), made monotone, capped at 1
    adj = np.empty(3)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, raw[i] * (3 - rank)))
        adj[i] = running
    assert [r["p_adjusted"] for r in rows] == pytest.approx(adj.tolist())


def test_logrank_by_hand():
    # A: events at 1 and 2; B: events at 3 and 4. Hand: O_A - E_A = 2 - 5/6, V = 1/4 + 2/9.
    chi2 = (2 - 5 / 6) ** 2 / (1 / 4 + 2 / 9)
    from scipy.stats import chi2 as chi2dist

    row = logrank_tests({"A": [1.0, 2.0], "B": [3.0, 4.0]}, horizon=10)[0]
    assert abs(row["statistic"]) == pytest.approx(math.sqrt(chi2))
    assert row["p"] == pytest.approx(chi2dist.sf(chi2, 1))


def test_kaplan_meier_with_censoring():
    t, s = kaplan_meier([2.0, float("nan"), 4.0, float("nan")], horizon=10)
    # at 2: 3/4 survive; at 4: 3/4 * 2/3 = 1/2; the two never-reaching runs are censored at 10
    assert list(t[:2]) == [2.0, 4.0] and list(s[:2]) == pytest.approx([0.75, 0.5])


def test_time_to_threshold_on_constructed_curves():
    steps = torch.tensor([[900.0, 600.0, 400.0, 60.0, 40.0],
                          [1000.0, 1000.0, 1000.0, 1000.0, 1000.0],
                          [50.0, 50.0, 50.0, 50.0, 50.0]])
    ttt = time_to_threshold(steps, [500, 50], window=1)
    assert ttt[0].tolist() == [3.0, 5.0]
    assert torch.isnan(ttt[1]).all()  # never: NaN, not capped
    assert ttt[2].tolist() == [1.0, 1.0]
    # moving average of 2: run 0 smoothed = [nan, 750, 500, 230, 50]
    assert moving_average(steps, 2)[0, 1:].tolist() == [750.0, 500.0, 230.0, 50.0]
    assert time_to_threshold(steps, [500, 50], window=2)[0].tolist() == [3.0, 5.0]
    # a truncated (not terminated) episode never counts, however short
    goal = torch.ones_like(steps, dtype=torch.bool)
    goal[2, :3] = False
    assert time_to_threshold(steps, [500], 1, goal)[2].item() == 4.0


# -- the report on a tiny real multirun -----------------------------------------------------
@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory):
    sweep = tmp_path_factory.mktemp("sweep")
    run_ok("srs_torchrl.train", "-m", "shaping=none,hsrs,nrs", "runs=3", "episodes=6", "env.max_steps=150",
        "env.metrics.asymptotic_window=2", "progress=false", "logger=none", f"hydra.sweep.dir={sweep}")
    return sweep


def independent_ttt(rows, threshold):
    """First episode with steps <= threshold that ended at the goal, per run (plain Python)."""
    out = {}
    for r in sorted(rows, key=lambda r: (int(r["run"]), int(r["episode"]))):
        key = int(r["run"])
        out.setdefault(key, None)
        if out[key] is None and int(r["steps"]) <= threshold and r["terminated"] == "1":
            out[key] = int(r["episode"])
    return out


def test_report_cells_are_computed_from_the_episode_files(tiny_sweep, tmp_path):
    out = tmp_path / "report"
    r = run_ok("srs_torchrl.report", str(tiny_sweep), "--out", str(out))
    assert "Time to threshold" in r.stdout and "SARSA" in r.stdout
    for f in ("report.md", "time_to_threshold.csv", "asymptotic.csv", "tests.csv",
              "learning_curves_fourrooms.png", "kaplan_meier_fourrooms.png", "subgoals_fourrooms.png"):
        assert (out / f).is_file(), f
    table = list(csv.DictReader((out / "time_to_threshold.csv").open()))
    asym = {r["method"]: r for r in csv.DictReader((out / "asymptotic.csv").open())}
    names = {"none": "SARSA", "hsrs": "HSRS", "nrs": "NRS"}
    for job in tiny_sweep.iterdir():
        if not (job / "episodes.csv").exists():
            continue
        method = names[job.name.split("_")[2]]
        rows = list(csv.DictReader((job / "episodes.csv").open()))
        for thr in (500, 300, 100, 50):
            ttt = independent_ttt(rows, thr)
            reached = [v for v in ttt.values() if v is not None]
            cell = next(c for c in table if c["method"] == method and c["threshold"] == f"{thr}")
            assert int(cell["never_reached"]) == sum(v is None for v in ttt.values())
            assert int(cell["runs"]) == len(ttt)
            if reached:
                assert float(cell["mean"]) == pytest.approx(np.mean(reached))
            else:
                assert cell["mean"] in ("", "nan")
        per_run = {}
        for r in rows:
            if int(r["episode"]) > 4:  # window 2 of 6 episodes
                per_run.setdefault(r["run"], []).append(int(r["steps"]))
        means = [np.mean(v) for v in per_run.values()]
        assert float(asym[method]["mean"]) == pytest.approx(np.mean(means))
        assert float(asym[method]["sd"]) == pytest.approx(np.std(means, ddof=1))
    # the paper's numbers sit beside ours for the paper's eta
    sarsa_500 = next(c for c in table if c["method"] == "SARSA" and c["threshold"] == "500")
    assert float(sarsa_500["paper_mean"]) == 3.2


def test_report_rejects_a_directory_without_jobs(tmp_path):
    r = run_module("srs_torchrl.report", str(tmp_path), timeout=120)
    assert r.returncode == 2 and "no finished job" in r.stderr


def test_submitit_local_launcher(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    sweep = tmp_path / "sweep"
    run_ok("srs_torchrl.train", "-m", "shaping=none,hsrs", "hydra/launcher=submitit_local",
        "hydra.launcher.timeout_min=10", "runs=1", "episodes=2", "env.max_steps=30", "progress=false", "logger=none",
        f"hydra.sweep.dir={sweep}")
    assert len(list(sweep.glob("*/summary.json"))) == 2


def test_every_experiment_preset_runs_on_a_tiny_budget(tmp_path):
    sweep = tmp_path / "sweep"
    # the epoch-budget presets (paper_pickplace, pickplace_single_goal, pickplace_folded,
    # fetchreach_single_goal, fetchpush_folded) run in tests/test_report_pickplace.py
    epoch_presets = ["*pickplace*", "fetchreach*", "fetchpush*"]
    run_ok("srs_torchrl.train", "-m", f"experiment=glob(*,exclude=[{','.join(epoch_presets)}])", "runs=1",
           "episodes=2", "env.max_steps=30", "progress=false", "logger=none", f"hydra.sweep.dir={sweep}")
    jobs = list(sweep.glob("*/summary.json"))
    # one job per preset: fourrooms_authors, pinball_authors, paper_*, eta_grid_* (their own sweeps
    # are not expanded inside a command-line sweep over presets)
    presets = [p for p in Path(CONF_DIR, "experiment").glob("*.yaml")
               if "pickplace" not in p.stem and not p.stem.startswith(("fetchreach", "fetchpush"))]
    assert len(jobs) == len(presets)


# -- the paper's convention, complete families, declared presets (constructed job directories) --
def fake_job(root: Path, name: str, env: str, method: str, eta: float, ttt: list, episodes: int = 10,
             threshold: float = 50, reproduces=None) -> Path:
    """A finished job whose run ``r`` first falls to ``threshold`` steps at episode ``ttt[r]`` (None: never)."""
    import json

    import yaml

    d = root / name
    d.mkdir(parents=True)
    cfg = {"env": {"name": env, "metrics": {"thresholds": [threshold], "smoothing": 1, "asymptotic_window": 2}},
           "shaping": {"name": method, "eta": eta}, "episodes": episodes, "reproduces": reproduces}
    (d / "config.yaml").write_text(yaml.safe_dump(cfg))
    (d / "summary.json").write_text(json.dumps({}))
    with (d / "episodes.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["run", "series", "episode", "steps", "terminated"])
        for r, k in enumerate(ttt):
            for e in range(1, episodes + 1):
                w.writerow([r, 0, e, int(threshold) - 10 if k is not None and e >= k else 2 * int(threshold), 1])
    return d


def report_of(root: Path, tmp_path: Path):
    from srs_torchrl.report import main

    out = tmp_path / "report"
    assert main([str(root), "--out", str(out), "--no-figures"]) == 0
    tables = {name: list(csv.DictReader((out / f"{name}.csv").open())) for name in ("time_to_threshold", "tests")}
    return (out / "report.md").read_text(), tables


def test_paper_tables_count_never_reaching_runs_as_the_budget(tmp_path):
    # issue 15, defect 1: SARSA reaches 50 steps at episodes 2 and 4, one run never (budget 10)
    root = tmp_path / "jobs"
    fake_job(root, "0_fourrooms_none", "fourrooms", "none", 0.0, [2, 4, None])
    fake_job(root, "1_fourrooms_hsrs", "fourrooms", "hsrs", 0.01, [1, 2, 3])
    fake_job(root, "2_fourrooms_nrs", "fourrooms", "nrs", 0.01, [None, None, None])
    md, t = report_of(root, tmp_path)
    sarsa = next(c for c in t["time_to_threshold"] if c["method"] == "SARSA")
    assert float(sarsa["mean_capped"]) == pytest.approx((2 + 4 + 10) / 3) and sarsa["budget"] == "10"
    # the comparison table: capped mean (S.D.) [never] beside the paper's 53.9 (17.8); the
    # reached-only means follow in their own, labelled table, with no paper column
    capped = f"{np.mean([2, 4, 10]):.2f} ({np.std([2, 4, 10], ddof=1):.2f}) [1] | 53.90 (17.80)"
    assert f"| 50 | 2.00 (1.00) | 35.90 (11.70) | {capped} | 10.00 (0.00) [3] | 376.00 (444.00) |" in md
    assert "never reached the threshold counted as the budget (10 episodes)" in md
    assert "| 50 | 2.00 (1.00) | 3.00 (1.41) [1] | - [3] |" in md and "Sample: only the runs that reached" in md
    # ANOVA and t-tests on the capped values (the paper's sample), beside the log-rank tests
    from scipy import stats

    capped_groups = ([1, 2, 3], [2, 4, 10], [10, 10, 10])
    row = next(r for r in t["tests"] if (r["a"], r["b"]) == ("HSRS", "SARSA"))
    assert float(row["anova_F_capped"]) == pytest.approx(stats.f_oneway(*capped_groups).statistic)
    assert float(row["p_capped"]) == pytest.approx(stats.ttest_ind([1, 2, 3], [2, 4, 10]).pvalue)
    assert row["logrank_p"] != ""
    # the reached-only family lacks NRS: no ANOVA, the reason in report.md, Holm over all 3 pairs
    assert row["anova_F_reached"] == "" and "NRS has no value (no run reached the threshold)" in md
    assert "- 50: ANOVA over HSRS, SARSA, NRS not computed: NRS has no value" in md
    raw = stats.ttest_ind([1, 2, 3], [2, 4]).pvalue
    assert float(row["p_holm_reached"]) == pytest.approx(min(1.0, 3 * raw))


def test_a_declared_reproduction_preset_gets_the_papers_numbers_marked(tmp_path):
    # issue 11, part 4: the authors' code values use eta 0.1 on four-rooms (the paper's text: 0.01)
    root = tmp_path / "jobs"
    fake_job(root, "0_fourrooms_hsrs", "fourrooms", "hsrs", 0.1, [1, 2], threshold=500, reproduces="authors")
    fake_job(root, "1_fourrooms_rsrs", "fourrooms", "rsrs", 0.1, [1, 2], threshold=500)  # declares nothing
    md, t = report_of(root, tmp_path)
    cells = {c["method"]: c for c in t["time_to_threshold"]}
    assert float(cells["HSRS"]["paper_mean"]) == 2.17 and float(cells["HSRS"]["paper_eta"]) == 0.01
    assert cells["RSRS"]["paper_mean"] == ""  # another eta, no declared preset: no paper number
    assert "| 500 | 1.50 (0.71) | 2.17 (1.54) † | 1.50 (0.71) | - |" in md
    assert "HSRS: ours eta 0.1 (`reproduces: authors`), the paper's eta 0.01" in md


def test_the_authors_presets_declare_what_they_reproduce():
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        # the defaults are the authors' code values, and say so; the text's presets say `paper`
        assert compose("config", overrides=["output_dir=/tmp/unused"]).reproduces == "authors"
        for preset, declared in (("fourrooms_authors", "authors"), ("pinball_authors", "authors"),
                                 ("paper_text_fourrooms", "paper"), ("paper_text_pinball", "paper"),
                                 ("paper_fourrooms", "paper"), ("eta_grid_pinball", "paper")):
            cfg = compose("config", overrides=[f"experiment={preset}", "output_dir=/tmp/unused"])
            assert cfg.reproduces == declared, preset


def test_the_report_scores_both_conventions_and_the_series_level_tests(tmp_path):
    """Four-rooms under the authors' analysis: the same times (their `recorded < thr` on moves - 1),
    the asymptote = mean of the last 10 recorded lengths (moves - 1)."""
    root = tmp_path / "jobs"
    fake_job(root, "0_fourrooms_none", "fourrooms", "none", 0.0, [2, 4, None], episodes=12)
    fake_job(root, "1_fourrooms_hsrs", "fourrooms", "hsrs", 0.01, [1, 2, 3], episodes=12)
    md, t = report_of(root, tmp_path)
    conv = list(csv.DictReader((tmp_path / "report" / "conventions.csv").open()))
    ttt = {c["method"]: c for c in t["time_to_threshold"]}
    for c in conv:
        if c["threshold"] == "50":  # the same episodes cross under both rules
            assert float(c["mean_capped"]) == pytest.approx(float(ttt[c["method"]]["mean_capped"]))
    hsrs = next(c for c in conv if c["method"] == "HSRS" and c["threshold"] == "asymptotic")
    # runs reach 40 steps at episodes 1, 2, 3 (else 100): the last 10 of 12 episodes, minus 1
    last10 = [np.mean([40] * 10) - 1, np.mean([40] * 10) - 1, np.mean([40] * 10) - 1]
    assert float(hsrs["mean_capped"]) == pytest.approx(np.mean(last10))
    assert "### Scored under the authors' convention" in md and "lengths -1" in md
    assert "### Series-level tests (runs nested in subgoal series)" in md and "| 50 | HSRS vs SARSA | 1 / 1 | - (-) |" in md  # one series each: no Welch test
    assert "### Robust aggregates: interquartile mean" in md
    assert "No job directory holds a `subgoals.csv`: not checked." in md
    # the CLI's --convention scores the tables by the authors' rule, ours beside them
    from srs_torchrl.report import main

    assert main([str(root), "--out", str(tmp_path / "authors"), "--no-figures", "--convention", "authors"]) == 0
    md2 = (tmp_path / "authors" / "report.md").read_text()
    assert "Scoring: the authors' convention" in md2 and "### Scored under our convention" in md2
    asym = list(csv.DictReader((tmp_path / "authors" / "asymptotic.csv").open()))
    assert float(next(a for a in asym if a["method"] == "HSRS")["mean"]) == pytest.approx(39.0)


def test_pooling_fills_in_agent_settings_added_after_a_job_ran():
    """A DDPG job from before ``agent.rollouts`` existed (its config lacks the key) ran ``sync``: it pools
    with a job that says ``rollouts: sync`` and is refused beside one that says ``async``; a missing key
    the report knows no past value of (``norm_goals``) is still refused."""
    from srs_torchrl.report import Job, _conditions

    def job(name, **agent):
        cfg = {"agent": {"name": "ddpg", "batch_size": 2048, "norm_goals": "relabelled", **agent},
               "shaping": {"name": "hsrs", "terminal_potential": "zero"}}
        for k in [k for k, v in cfg["agent"].items() if v is None]:
            del cfg["agent"][k]
        curve = np.zeros((1, 3))
        return Job(Path(name), "pickplace", "hsrs", 1.0, cfg, curve, np.ones((1, 3), bool), np.zeros(1), "success")

    old, sync = job("old"), job("sync", rollouts="sync")
    assert [len(js) for js in _conditions([old, sync]).values()] == [2]
    with pytest.raises(ValueError, match="differ in agent"):
        _conditions([old, job("async", rollouts="async")])
    with pytest.raises(ValueError, match="differ in agent"):
        _conditions([sync, job("no_norm_goals", rollouts="sync", norm_goals=None)])
