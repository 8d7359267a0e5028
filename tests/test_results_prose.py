"""The prose of docs/results/*/README.md agrees with the committed data it quotes.

Each test recomputes a number that a results README quotes (from the committed ``report.md``
tables, ``time_to_threshold.csv``, ``asymptotic.csv``, ``tests.csv``, the jobs' ``summary.json``
and ``config.yaml``, and the paper's table in ``srs_torchrl/data/paper/results.csv``) and checks
that the README holds it, formatted as written. A test fails when the data and the prose part.
The README text is compared with its whitespace collapsed, so rewrapping a paragraph is free.
"""
from __future__ import annotations

import csv
import gzip
import json
import math
import re
from collections import defaultdict
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "docs" / "results"
PAPER = ROOT / "srs_torchrl" / "data" / "paper" / "results.csv"
PINBALL_DATA = ROOT / "srs_torchrl" / "data" / "pinball"
THRESHOLDS = ("3000", "2000", "1000", "500")
BUDGET = 250  # pinball's episodes; a never-reaching run counts as the budget (the paper's convention)


# -- readers ---------------------------------------------------------------------------------
@lru_cache(maxsize=None)
def _readme(folder: str = "") -> str:
    """A results README with its whitespace collapsed (``""``: docs/results/README.md)."""
    path = (RESULTS / folder / "README.md") if folder else RESULTS / "README.md"
    return " ".join(path.read_text().split())


def _assert_in(needle: str, folder: str = "") -> None:
    where = f"docs/results/{folder + '/' if folder else ''}README.md"
    assert needle in _readme(folder), f"{where} does not say {needle!r} (recomputed from the data)"


@lru_cache(maxsize=None)
def _summary(folder: str, job: str) -> dict:
    base = RESULTS / folder / "jobs" / job
    gz = base / "summary.json.gz"
    text = gzip.decompress(gz.read_bytes()).decode() if gz.exists() else (base / "summary.json").read_text()
    return json.loads(text)


def _config_value(folder: str, job: str, section: str, key: str) -> str:
    """``section.key`` of a job's config.yaml (flat two-level lookup; no yaml dependency)."""
    current = None
    for line in (RESULTS / folder / "jobs" / job / "config.yaml").read_text().splitlines():
        if line and not line.startswith(" "):
            current = line.rstrip(":").split(":")[0]
            if current == section and ":" in line and line.split(":", 1)[1].strip():
                return line.split(":", 1)[1].strip()
        elif current == section and line.startswith("  ") and not line.startswith("   "):
            k, _, v = line.strip().partition(":")
            if k == key:
                return v.strip()
    raise KeyError(f"{folder}/{job}: no {section}.{key}")


def _jobs(folder: str) -> list[str]:
    return sorted(p.name for p in (RESULTS / folder / "jobs").iterdir() if p.is_dir())


def _job_of(folder: str, method: str, eta: float | None = None) -> str:
    found = []
    for job in _jobs(folder):
        s = _summary(folder, job)
        if s["method"] != method:
            continue
        if eta is not None and not math.isclose(float(_config_value(folder, job, "shaping", "eta")), eta):
            continue
        found.append(job)
    assert len(found) == 1, f"{folder}: jobs {found} for {method} eta={eta}"
    return found[0]


@lru_cache(maxsize=None)
def _csv(folder: str, name: str) -> tuple[dict, ...]:
    return tuple(csv.DictReader((RESULTS / folder / name).open()))


def _ttt(folder: str, method: str, threshold: str) -> dict:
    rows = [r for r in _csv(folder, "time_to_threshold.csv") if r["method"] == method and r["threshold"] == threshold]
    assert len(rows) == 1, (folder, method, threshold)
    return rows[0]


def _asym(folder: str, method: str) -> dict:
    rows = [r for r in _csv(folder, "asymptotic.csv") if r["method"] == method]
    assert len(rows) == 1, (folder, method)
    return rows[0]


@lru_cache(maxsize=None)
def _paper() -> dict:
    """(domain, threshold or '', method) -> (mean, sd) as the paper's table writes them."""
    return {(r["domain"], r["threshold"], r["method"]): (r["mean"], r["sd"]) for r in csv.DictReader(PAPER.open())}


def _capped(summary: dict, threshold: str, budget: int = BUDGET, series: set | None = None) -> np.ndarray:
    return np.array([budget if r["time_to_threshold"][threshold] is None else r["time_to_threshold"][threshold]
                     for r in summary["per_run"] if series is None or r["series"] in series], dtype=float)


def _series_means(summary: dict, threshold: str, budget: int = BUDGET) -> dict[int, float]:
    by = defaultdict(list)
    for r in summary["per_run"]:
        v = r["time_to_threshold"][threshold]
        by[r["series"]].append(budget if v is None else v)
    return {k: float(np.mean(v)) for k, v in sorted(by.items())}


def _p(p: float) -> str:
    """Two significant digits, trailing zeros kept (0.30, 0.020), as the READMEs write p."""
    return f"{p:#.2g}"


def _outside_one_paper_sd(folder: str) -> tuple[set, set]:
    """The cells where |ours - paper| > the paper's S.D.: {(method, threshold)}, {method} (asymptote)."""
    cells = {(r["method"], r["threshold"]) for r in _csv(folder, "time_to_threshold.csv")
             if r["paper_mean"] and abs(float(r["mean_capped"]) - float(r["paper_mean"])) > float(r["paper_sd"])}
    asym = {r["method"] for r in _csv(folder, "asymptotic.csv")
            if r["paper_mean"] and abs(float(r["mean"]) - float(r["paper_mean"])) > float(r["paper_sd"])}
    return cells, asym


# -- 1. pinball at 500 steps: the four-method ANOVA ------------------------------------------
def test_pinball_500_step_anova_is_the_four_method_one():
    folder = "pinball_authors"
    groups = {m: _capped(_summary(folder, _job_of(folder, m)), "500") for m in ("hsrs", "rsrs", "none", "nrs")}
    p4 = stats.f_oneway(*groups.values()).pvalue
    p3 = stats.f_oneway(groups["hsrs"], groups["rsrs"], groups["none"]).pvalue
    row = [r for r in _csv(folder, "tests.csv") if r["threshold"] == "500.0"][0]
    assert float(row["anova_p_capped"]) == pytest.approx(p4, rel=1e-6)  # tests.csv / report.md is four-method
    _assert_in(f"one-way ANOVA over HSRS, RSRS, AC and NRS: p = {p4:.2g}", folder)
    _assert_in(f"over HSRS, RSRS and AC only, p = {p3:.2g}", folder)
    assert "ANOVA p = 0.0036" not in _readme(folder)
    pairs = {(r["a"], r["b"]): r for r in _csv(folder, "tests.csv") if r["threshold"] == "500.0"}
    hr = pairs[("HSRS", "RSRS")]
    _assert_in(f"HSRS vs RSRS is not significant (p = {float(hr['p_capped']):.2g}, "
               f"Holm {float(hr['p_holm_capped']):.2g})", folder)
    worst = max(float(pairs[k]["p_holm_capped"]) for k in
                [("HSRS", "AC"), ("HSRS", "NRS"), ("RSRS", "AC"), ("RSRS", "NRS")])
    assert worst < 0.05
    _assert_in(f"HSRS and RSRS beat both (Holm-adjusted p <= {_p(worst)})", folder)


# -- 2. "matches within one S.D.": the rule named, its exceptions listed ----------------------
@pytest.mark.parametrize("folder", ["pinball_authors", "pinball_authors_1_10"])
def test_pinball_one_paper_sd_rule_and_its_exceptions(folder):
    cells, asym = _outside_one_paper_sd(folder)
    n_cells = sum(1 for r in _csv(folder, "time_to_threshold.csv") if r["paper_mean"])
    _assert_in("|ours - paper| <= the paper's S.D.", folder)
    _assert_in(f"in {n_cells - len(cells)} of the {n_cells} threshold cells", folder)
    assert not asym, f"{folder}: asymptotes outside one paper S.D.: {asym}"
    _assert_in("every asymptote" if folder.endswith("1_10") else "all four asymptotes", folder)
    for method, thr in sorted(cells):
        mean = float(_ttt(folder, method, thr)["mean_capped"])
        pm, psd = _paper()[("pinball", thr, method)]
        _assert_in(f"{method} at {thr} steps, {mean:.2f} vs the paper's {pm} (S.D. {psd})", folder)
    assert cells == {("RSRS", "500")}  # the prose names exactly this exception


def test_pinball_rsrs_500_cell_in_the_overview_and_its_context():
    full = float(_ttt("pinball_authors", "RSRS", "500")["mean_capped"])
    tenth = float(_ttt("pinball_authors_1_10", "RSRS", "500")["mean_capped"])
    pm, psd = _paper()[("pinball", "500", "RSRS")]
    _assert_in(f"Except RSRS at 500 steps: {full:.2f} vs the paper's {pm} (S.D. {psd})")
    _assert_in(f"(at 1/10 scale: {tenth:.2f})")
    cells, _ = _outside_one_paper_sd("pinball_authors")
    _assert_in(f"in {16 - len(cells)} of the 16 threshold cells")
    row = _ttt("pinball_authors", "RSRS", "500")
    _assert_in(f"{full - float(pm):.2f} episodes above it, under one of our S.D.s there "
               f"({float(row['sd_capped']):.2f})", "pinball_authors")
    others = sorted((_paper()[("pinball", "500", m)][1] for m in ("HSRS", "AC", "NRS")), key=float)
    _assert_in(f"at 500 steps ({others[0]}-{others[-1]})", "pinball_authors")


def test_fourrooms_authors_one_paper_sd_rule():
    cells, asym = _outside_one_paper_sd("fourrooms_authors")
    assert not cells, f"fourrooms_authors: threshold cells outside one paper S.D.: {cells}"
    _assert_in("**Matches** within one of the paper's S.D.s (|ours - paper| <= the paper's S.D.), at every threshold,")
    assert asym == {"HSRS", "RSRS", "NRS"}
    for m in ("HSRS", "RSRS"):
        r = _asym("fourrooms_authors", m)
        pm, psd = _paper()[("fourrooms", "", m)]
        _assert_in(f"{float(r['mean']):.2f} ({float(r['sd']):.2f}) vs {pm} ({psd}) ({m})")
    pm, psd = _paper()[("fourrooms", "", "NRS")]
    _assert_in(f"{float(_asym('fourrooms_authors', 'NRS')['mean']):.2f} vs {pm} (S.D. {psd}), is not")


def test_fourrooms_paper_one_paper_sd_rule_and_ranges():
    folder = "fourrooms_paper"
    cells, asym = _outside_one_paper_sd(folder)
    for m in ("HSRS", "RSRS", "SARSA"):
        assert {(m, "100"), (m, "50")} <= cells and m in asym
    assert cells - {(m, t) for m in ("HSRS", "RSRS", "SARSA") for t in ("100", "50")} == {("HSRS", "300")}
    assert not any(m == "NRS" for m, _ in cells) and "NRS" not in asym
    r = _ttt(folder, "HSRS", "300")
    pm, psd = _paper()[("fourrooms", "300", "HSRS")]
    _assert_in(f"HSRS also at 300 steps ({float(r['mean_capped']):.2f} vs {pm} (S.D. {psd}))")
    _assert_in("NRS's cells, the asymptote included, are all within its paper S.D.s")

    def span(values):
        return f"{round(min(values))}-{round(max(values))}"

    rows = _csv(folder, "time_to_threshold.csv")
    _assert_in(f"every method needs {span([float(r['mean_capped']) for r in rows if r['threshold'] == '100'])} "
               "episodes to reach 100 steps")
    _assert_in(f"and {span([float(r['mean_capped']) for r in rows if r['threshold'] == '50'])} to reach 50")
    _assert_in(f"the asymptotic length is {span([float(r['mean']) for r in _csv(folder, 'asymptotic.csv')])} steps")


# -- 3. RSRS runs the 10 shipped random series (pick-and-place: one fresh series per run) -----------
def _rsrs_jobs():
    for folder in sorted(p.name for p in RESULTS.iterdir() if (p / "jobs").is_dir()):
        for job in _jobs(folder):
            if "rsrs" in job:
                yield folder, job


@pytest.mark.parametrize("folder,job", list(_rsrs_jobs()), ids=lambda x: str(x))
def test_rsrs_jobs_run_the_10_shipped_series(folder, job):
    s = _summary(folder, job)
    subgoals = _config_value(folder, job, "shaping", "subgoals")
    # "random" (the domain's shipped file), or that file named by its path (Gymnasium jobs before
    # env.subgoal_files: shaping.subgoals=srs_torchrl/data/doorkey/random_subgoals.yaml)
    assert subgoals == "random" or re.fullmatch(r"(srs_torchrl/)?data/\w+/random_subgoals\.\w+", subgoals), subgoals
    runs = int(_config_value(folder, job, "runs", ""))  # a top-level key
    per_series = defaultdict(int)
    for r in s["per_run"]:
        per_series[r["series"]] += 1
    if s["env"] == "pickplace":  # conf/shaping/rsrs.yaml: pick-and-place draws one fresh series per run
        assert len(per_series) == runs and set(per_series.values()) == {1}, (folder, job, dict(per_series))
        _assert_in("a random series of two box subgoals drawn once per run", folder)
        return
    assert len(per_series) == 10 and set(per_series.values()) == {runs}, (folder, job, dict(per_series))
    if "random series" in _readme(folder):
        _assert_in(f"the 10 shipped random series x {runs} runs", folder)
    elif "series x" in _readme(folder):  # fourrooms_paper: "HSRS, RSRS, NRS: 10 series x 100 runs"
        _assert_in(f"RSRS, NRS: 10 series x {runs} runs", folder)


def test_shipped_random_series_are_10_and_no_readme_claims_other_counts():
    for domain in ("pinball", "fourrooms"):
        rows = list(csv.DictReader((ROOT / "srs_torchrl" / "data" / domain / "random_subgoals.csv").open()))
        assert len({r["series"] for r in rows}) == 10
    _assert_in("RSRS the 10 shipped random series x 100 runs")
    for path in [RESULTS / "README.md", *sorted(RESULTS.glob("*/README.md"))]:
        text = " ".join(path.read_text().split())
        counts = {int(n) for n in re.findall(r"(\d+) (?:shipped )?random series", text)}
        assert counts <= {10}, f"{path}: random series counts {counts}"
        assert "1000 series" not in text


# -- 4. the off-by-one of the authors' runner ---------------------------------------------------
def test_authors_threshold_rule_equals_ours_on_four_rooms():
    """Their recorded length is moves - 1 (0-based index); ``index < thr`` iff ``moves <= thr`` for
    whole move counts, and four-rooms does not average (smoothing 1): the times are identical."""
    moves = np.arange(1, 1001)
    for job in _jobs("fourrooms_authors"):
        text = (RESULTS / "fourrooms_authors" / "jobs" / job / "config.yaml").read_text()
        assert re.search(r"^\s+smoothing: 1$", text, re.M), job
        thresholds = [float(t) for t in re.findall(r"^\s+- (\d+(?:\.\d+)?)$", text, re.M)]
        assert thresholds
        for thr in thresholds:
            assert np.array_equal(moves - 1 < thr, moves <= thr)
    text = _readme()
    assert "our 51" not in text and "their \"50\"" not in text
    _assert_in("so every run's time to threshold is the same under both rules. "
               "It affects the recorded asymptotic length only.")
    m = float(_asym("fourrooms_authors", "HSRS")["mean"])
    _assert_in(f"Our {m:.2f} - 1 = {m - 1:.2f}")


# -- 5. AC's gap to the paper at 3000 steps against the paper's standard error -----------------
def test_pinball_3000_step_gap_against_the_papers_standard_error():
    folder = "pinball_authors"
    for method in ("AC", "HSRS"):
        r = _ttt(folder, method, "3000")
        pm, psd = _paper()[("pinball", "3000", method)]
        diff = float(r["mean_capped"]) - float(pm)
        se = float(psd) / math.sqrt(int(r["runs"]))  # the paper ran as many runs as this full scale
        assert diff > se, f"{method}: {diff} within the paper's s.e. {se}"
        if method == "AC":
            _assert_in(f"AC's is {float(r['mean_capped']):.2f} - {pm} = {diff:.2f}, {diff / se:.1f} times the "
                       f"paper's s.e. (S.D. {psd} over {r['runs']} runs: {se:.2f}), so not within one s.e.", folder)
        else:
            _assert_in(f"HSRS's is {diff:.2f}, {diff / se:.1f} times its s.e. ({psd} over {r['runs']} runs: "
                       f"{se:.2f})", folder)
    assert "within the standard error of the paper's own means for AC" not in _readme(folder)
    hs = _ttt(folder, "HSRS", "3000")
    _assert_in(f"adds about {float(hs['mean_capped']) - float(hs['mean']):.1f} to its mean", folder)


# -- 6. the pinball eta grid: best eta per method and threshold ----------------------------------
GRID = "eta_grid_pinball_authors_r2"
ETAS = (10.0, 100.0, 1000.0, 10000.0)


def _grid_mean(method: str, eta: float, thr: str) -> float:
    return float(_ttt(GRID, f"{method} eta={eta:g}", thr)["mean_capped"])


def _grid_asym(method: str, eta: float) -> float:
    return float(_asym(GRID, f"{method} eta={eta:g}")["mean"])


def test_pinball_grid_nrs_best_eta_per_threshold():
    best = {t: min(ETAS, key=lambda e: _grid_mean("NRS", e, t)) for t in THRESHOLDS}
    by_eta = defaultdict(list)
    for t in THRESHOLDS:
        by_eta[best[t]].append(t)
    assert list(by_eta) == [100.0, 1000.0] and all(len(v) == 2 for v in by_eta.values()), best
    (e1, (t1, t2)), (e2, (t3, t4)) = by_eta.items()
    m = lambda e, t: f"{_grid_mean('NRS', e, t):.2f}"  # noqa: E731
    _assert_in(f"NRS's best eta depends on the threshold: eta {e1:g} to {t1} and {t2} steps ({m(e1, t1)} and "
               f"{m(e1, t2)} episodes, against {m(e2, t1)} and {m(e2, t2)} at eta {e2:g}), eta {e2:g} to {t3} "
               f"and {t4} steps ({m(e2, t3)} and {m(e2, t4)}, against {m(e1, t3)} and {m(e1, t4)} at eta {e1:g})",
               GRID)
    a_best = min(ETAS, key=lambda e: _grid_asym("NRS", e))
    assert a_best == e2
    _assert_in(f"and for the asymptote ({_grid_asym('NRS', e2):.1f} steps, against {_grid_asym('NRS', e1):.1f} "
               f"at eta {e1:g})", GRID)
    assert "Their best point is eta 1000" not in _readme(GRID)


def test_pinball_grid_rsrs_and_hsrs_numbers():
    assert all(min(ETAS, key=lambda e: _grid_mean("RSRS", e, t)) == 1000.0 for t in THRESHOLDS)
    assert min(ETAS, key=lambda e: _grid_asym("RSRS", e)) == 1000.0
    vals = [f"{_grid_mean('RSRS', 1000.0, t):.2f}" for t in THRESHOLDS]
    _assert_in(f"RSRS is best at eta 1000 at every threshold ({vals[0]}, {vals[1]}, {vals[2]} and {vals[3]} "
               f"episodes to 3000, 2000, 1000 and 500 steps) and for the asymptote "
               f"({_grid_asym('RSRS', 1000.0):.1f} steps;", GRID)
    h = {e: f"{_grid_asym('HSRS', e):.1f}" for e in ETAS}
    _assert_in(f"Asymptotic lengths: {h[1000.0]} steps at eta 1000, {h[100.0]} at 100, {h[10.0]} at 10, "
               f"{h[10000.0]} at 10000.", GRID)
    for method in ("HSRS", "RSRS", "NRS"):
        assert max(ETAS, key=lambda e: _grid_asym(method, e)) == 10000.0
    _assert_in("every method has its longest asymptote there (HSRS {}, RSRS {}, NRS {} steps)".format(
        *(f"{_grid_asym(m, 10000.0):.1f}" for m in ("HSRS", "RSRS", "NRS"))), GRID)
    slowest = {m: max(ETAS, key=lambda e: _grid_mean(m, e, "3000")) for m in ("HSRS", "RSRS", "NRS")}
    assert slowest == {"HSRS": 10000.0, "RSRS": 10.0, "NRS": 10000.0}
    _assert_in(f"HSRS and NRS are slowest to 3000 steps there ({_grid_mean('HSRS', 10000.0, '3000'):.2f} and "
               f"{_grid_mean('NRS', 10000.0, '3000'):.2f} episodes); RSRS is slowest to 3000 steps at eta 10 "
               f"({_grid_mean('RSRS', 10.0, '3000'):.2f})", GRID)
    assert "every method is slowest" not in _readme(GRID)


def test_pinball_grid_eta_100_against_1000():
    ses, significant = [], []
    for method in ("hsrs", "rsrs", "nrs"):
        for t in THRESHOLDS:
            a = _capped(_summary(GRID, _job_of(GRID, method, 100.0)), t)
            b = _capped(_summary(GRID, _job_of(GRID, method, 1000.0)), t)
            ses += [a.std(ddof=1) / math.sqrt(len(a)), b.std(ddof=1) / math.sqrt(len(b))]
            p = stats.ttest_ind(a, b, equal_var=False).pvalue
            if p < 0.05:
                significant.append((method, t, p))
    _assert_in(f"the standard error of a mean at these two etas is {min(ses):.1f}-{max(ses):.1f} episodes", GRID)
    assert [(m, t) for m, t, _ in significant] == [("nrs", "500")]
    _assert_in(f"one has p < 0.05: NRS at 500 steps (p = {_p(significant[0][2])}, not corrected", GRID)


# -- 7. "eta 1 deteriorates performance" holds with Phi(goal) = 0 --------------------------------
@pytest.mark.parametrize("folder", ["eta_grid_fourrooms", "eta_grid_fourrooms_authors"])
def test_fourrooms_eta_grid_statement_is_conditional_on_the_terminal_potential(folder):
    for job in _jobs(folder):
        if "none" not in job:
            assert _config_value(folder, job, "shaping", "terminal_potential") == "zero", job
    _assert_in("Matches the paper's conclusion, qualitatively, with our terminal potential.", folder)
    _assert_in("(Phi(goal) = 0, `shaping.terminal_potential=zero`, the default)", folder)
    _assert_in("`../eta_grid_fourrooms_authors_tpa/`", folder)
    _assert_in("`../eta_grid_fourrooms_tpa/`", folder)
    eta1 = _ttt(folder, "HSRS eta=1", "50")
    _assert_in(f"at eta 1, {eta1['never_reached']} of the 1000 HSRS runs never reach 50 steps", folder)


def test_fourrooms_eta_grid_hsrs_best_eta_numbers():
    a, b = _ttt("eta_grid_fourrooms", "HSRS eta=0.1", "50"), _ttt("eta_grid_fourrooms", "HSRS eta=0.01", "50")
    _assert_in(f"For HSRS at 50 steps: {float(a['mean_capped']):.2f} ({float(a['sd_capped']):.2f}) episodes at eta "
               f"0.1 against {float(b['mean_capped']):.2f} ({float(b['sd_capped']):.2f}) at 0.01", "eta_grid_fourrooms")


# -- 8. HSRS vs RSRS over series, not runs --------------------------------------------------------
def _series_level(folder: str) -> dict[str, float]:
    h = _summary(folder, _job_of(folder, "hsrs"))
    r = _summary(folder, _job_of(folder, "rsrs"))
    out = {}
    for t in THRESHOLDS:
        hm, rm = _series_means(h, t), _series_means(r, t)
        assert len(hm) == len(rm) == 10
        out[t] = stats.ttest_ind(list(hm.values()), list(rm.values()), equal_var=False).pvalue
    return out


def test_pinball_series_level_welch_p_values():
    p = {t: _p(v) for t, v in _series_level("pinball_authors").items()}
    _assert_in(f"p = {p['3000']} at 3000 steps, {p['2000']} at 2000, {p['1000']} at 1000 and {p['500']} at 500",
               "pinball_authors")
    _assert_in(f"p = {p['3000']}, {p['2000']}, {p['1000']} and {p['500']} at 3000, 2000, 1000 and 500 steps")
    _assert_in("the run-level p-values overstate the evidence", "pinball_authors")
    _assert_in("overstate the evidence")
    # the run-level Holm p-values the prose puts beside them
    holm = {r["threshold"]: float(r["p_holm_capped"]) for r in _csv("pinball_authors", "tests.csv")
            if (r["a"], r["b"]) == ("HSRS", "RSRS")}
    h = [f"{holm[t]:.2g}" for t in ("3000.0", "2000.0", "1000.0")]
    _assert_in(f"Over runs HSRS is faster than RSRS (Holm-adjusted p = {h[0]}, {h[1]} and {h[2]} at 3000, 2000 "
               "and 1000 steps)")
    _assert_in(f"(Holm-adjusted t-tests p = {h[0]}, {h[1]}, {h[2]}; log-rank p", "pinball_authors")
    p10 = {t: _p(v) for t, v in _series_level("pinball_authors_1_10").items()}
    _assert_in(f"HSRS vs RSRS gives p = {p10['3000']} at 3000 steps, {p10['2000']} at 2000 and {p10['1000']} at "
               "1000", "pinball_authors_1_10")


def test_pinball_random_series_2_and_6_carry_the_effect():
    folder = "pinball_authors"
    h = _series_means(_summary(folder, _job_of(folder, "hsrs")), "3000")
    r = _series_means(_summary(folder, _job_of(folder, "rsrs")), "3000")
    slow = sorted(r, key=r.get)[-2:]
    assert sorted(slow) == [2, 6]
    _assert_in(f"mostly from random series 2 and 6 (3000-step means {r[2]:.1f} and {r[6]:.1f} episodes", folder)
    rest = [v for k, v in r.items() if k not in (2, 6)]
    _assert_in(f"the other eight random series {min(rest):.1f}-{max(rest):.1f}, "
               f"the human series {min(h.values()):.1f}-{max(h.values()):.1f}", folder)
    rsrs = _summary(folder, _job_of(folder, "rsrs"))
    without = _capped(rsrs, "3000", series=set(r) - {2, 6}).mean()
    hsrs_mean = float(_ttt(folder, "HSRS", "3000")["mean_capped"])
    _assert_in(f"without series 2 and 6 RSRS's 3000-step mean is {without:.2f}, HSRS's {hsrs_mean:.2f}", folder)
    _assert_in(f"the series' 3000-step mean, {r[8]:.1f}, is not slow", folder)


def test_pinball_random_subgoal_centres_inside_obstacles():
    torch = pytest.importorskip("torch")
    from srs_torchrl.envs.pinball_map import PinballMap

    pmap = PinballMap.standard("simple")
    rows = list(csv.DictReader((PINBALL_DATA / "random_subgoals.csv").open()))
    xy = torch.tensor([[float(r["x"]), float(r["y"])] for r in rows], dtype=torch.float64)
    inside = {(int(r["series"]), int(r["order"])) for r, free in zip(rows, pmap.is_free(xy).tolist()) if not free}
    assert inside == {(2, 1), (6, 1), (8, 2)}
    human = list(csv.DictReader((PINBALL_DATA / "human_subgoals.csv").open()))
    hxy = torch.tensor([[float(r["x"]), float(r["y"])] for r in human], dtype=torch.float64)
    assert bool(pmap.is_free(hxy).all())

    # The share of each subgoal circle where the ball's centre fits (clear of every edge by the ball radius).
    g = torch.linspace(-1.0, 1.0, 161, dtype=torch.float64)
    disc = torch.stack(torch.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    disc = disc[(disc ** 2).sum(-1) < 1.0]

    def fits(series: int, order: int) -> float:
        r = next(r for r in rows if (int(r["series"]), int(r["order"])) == (series, order))
        pts = torch.tensor([float(r["x"]), float(r["y"])], dtype=torch.float64) + disc * float(r["radius"])
        return float(pmap.is_free(pts, margin=pmap.ball_radius).double().mean())

    share2 = fits(2, 1)
    assert 0.0 < share2 < 0.5 and fits(6, 1) == 0.0 and fits(8, 2) == 0.0 and fits(8, 1) == 1.0
    _assert_in(f"the ball's centre fits into {round(100 * share2)}% of series 2's first subgoal circle and into "
               "none of series 6's", "pinball_authors")
    _assert_in("Random series 8's second subgoal is inside an obstacle too, and out of reach; its first is free",
               "pinball_authors")


# -- other numbers the rewritten prose quotes -----------------------------------------------------
def test_pinball_1_10_never_reached_counts():
    folder = "pinball_authors_1_10"
    counts = {m: [int(_ttt(folder, m, t)["never_reached"]) for t in ("3000", "2000")]
              for m in ("HSRS", "RSRS", "AC", "NRS")}
    flat = [c for v in counts.values() for c in v]
    _assert_in(f"Between {min(flat)} and {max(flat)} runs of each method never reach 3000 or 2000 steps", folder)
    _assert_in("(" + ", ".join(f"{m} {a} and {b}" for m, (a, b) in counts.items()) + ")", folder)


def test_fourrooms_factors_slip_asymptotes():
    folder = "fourrooms_factors"
    jobs = ("sarsa_lr0.25_slip", "hsrs_lr0.25_slip")
    means = sorted(_summary(folder, j)["asymptotic_steps"]["mean"] for j in jobs)
    lowest = min(r["asymptotic_steps"] for j in jobs for r in _summary(folder, j)["per_run"])
    for j in jobs:
        assert float(_config_value(folder, j, "env", "slip")) > 0.3
    floor = math.floor(lowest * 10) / 10
    _assert_in(f"({means[0]:.1f} and {means[1]:.1f} at lr 0.25), and no run of one below {floor:.1f}", folder)


# -- 9. the second pass: the authors' scoring, series-level tests, the NRS entry bonus ---------------
def _conv(folder: str, method: str, threshold: str, convention: str = "authors") -> dict:
    rows = [r for r in _csv(folder, "conventions.csv")
            if (r["method"], r["threshold"], r["convention"]) == (method, threshold, convention)]
    assert len(rows) == 1, (folder, method, threshold)
    return rows[0]


def _series_test(folder: str, threshold: str, a: str, b: str) -> dict:
    rows = [r for r in _csv(folder, "series_tests.csv") if (r["threshold"], r["a"], r["b"]) == (threshold, a, b)]
    assert len(rows) == 1, (folder, threshold, a, b)
    return rows[0]


def _g2(p: str) -> str:
    """A p-value as the READMEs write it: two significant digits, scientific below 1e-4."""
    x = float(p)
    return f"{x:.1e}" if x < 1e-4 else f"{x:.2g}"


def test_fourrooms_authors_asymptote_under_the_authors_convention():
    folder = "fourrooms_authors"
    for thr in ("500", "300", "100", "50"):
        for m in ("HSRS", "RSRS", "SARSA", "NRS"):
            c = _conv(folder, m, thr)
            assert float(c["mean_capped"]) == pytest.approx(float(c["headline_mean"]))  # the same times
    cells = []
    for m in ("HSRS", "RSRS", "SARSA"):
        c = _conv(folder, m, "asymptotic")
        pm, psd = _paper()[("fourrooms", "", m)]
        cells.append(f"{float(c['mean_capped']):.2f} ({float(c['sd_capped']):.2f})")
        if m != "SARSA":
            assert abs(float(c["mean_capped"]) - float(pm)) <= float(psd)  # "now within one paper S.D."
    _assert_in(f"HSRS {cells[0]} against the paper's 19.1 (0.4), RSRS {cells[1]} against 19.1 (0.41), "
               f"SARSA {cells[2]} against 24.9 (13.5)", folder)
    h, r = (float(_conv(folder, m, "asymptotic")["mean_capped"]) for m in ("HSRS", "RSRS"))
    _assert_in(f"HSRS's is {h:.2f} and RSRS's {r:.2f}, both within one paper S.D.")


def test_fourrooms_authors_series_level_claims():
    folder = "fourrooms_authors"
    t50, t100 = _series_test(folder, "50", "HSRS", "SARSA"), _series_test(folder, "100", "HSRS", "SARSA")
    assert t50["survives"] == "True" and t100["survives"] == "False"
    _assert_in(f"at 50 steps it survives (Welch on series means, Holm p = {_g2(t50['p_welch_holm'])}; mixed "
               f"model, Holm p = {_g2(t50['p_mixed_holm'])}); at 100 steps the Welch test holds (Holm p = "
               f"{_g2(t100['p_welch_holm'])}) and the mixed model does not (Holm p = {_g2(t100['p_mixed_holm'])})",
               folder)
    assert all(_series_test(folder, t, "HSRS", "RSRS")["survives"] == "True" for t in ("500", "300", "100", "50"))
    rs = _series_test(folder, "50", "RSRS", "SARSA")
    assert rs["survives"] == "False"
    _assert_in(f"RSRS faster than SARSA at 50 steps (run level p = {_g2(rs['p_run_holm'])}) does not survive "
               f"(Welch Holm p = {_g2(rs['p_welch_holm'])})", folder)


def test_the_nrs_entry_bonus_numbers():
    folder = "fourrooms_nrs_entry_bonus"
    label = "NRS (entry bonus)"
    r50, r100, r500 = (_ttt(folder, label, t) for t in ("50", "100", "500"))
    a = _asym(folder, label)
    _assert_in(f"{r50['never_reached']} of 100 runs never reach 50 steps "
               f"({float(r50['mean_capped']):.2f} ({float(r50['sd_capped']):.2f}) episodes, capped at 1000) and "
               f"{r100['never_reached']} never reach 100; the asymptote is {float(a['mean']):.2f} "
               f"({float(a['sd']):.2f}) steps", folder)
    _assert_in(f"(500 steps: {float(r500['mean']):.2f} episodes over the {100 - int(r500['never_reached'])} runs", folder)
    nrs, nrs_a = _ttt(folder, "NRS", "50"), _asym(folder, "NRS")
    _assert_in(f"NRS {float(nrs['mean_capped']):.2f} ({float(nrs['sd_capped']):.2f}) episodes to 50 steps, "
               f"asymptote {float(nrs_a['mean']):.2f} ({float(nrs_a['sd']):.2f})", folder)
    _assert_in(f"{r50['never_reached']} of 100 runs never reach 50 steps and the asymptote is {float(a['mean']):.2f} "
               "steps")
    s = _summary(folder, "nrs_entry_bonus")
    assert _config_value(folder, "nrs_entry_bonus", "shaping", "variant") == "entry_bonus"
    _assert_in(f"{round(s['wall_s'])} s for the entry-bonus job ({s['env_steps']:.2e} env steps", folder)


def test_pinball_under_the_authors_convention():
    folder = "pinball_authors"
    cells = []
    for m in ("HSRS", "RSRS", "AC", "NRS"):
        c = _conv(folder, m, "3000")
        pm, psd = _paper()[("pinball", "3000", m)]
        cells.append(f"{float(c['mean_capped']):.2f} ({float(c['sd_capped']):.2f}) against {'the paper' + chr(39) + 's ' if m == 'HSRS' else ''}{pm} ({psd})")
    _assert_in(f"HSRS {cells[0]}, RSRS {cells[1]}, AC {cells[2]}, NRS {cells[3]}", folder)
    top = [f"{float(_conv(folder, m, '3000')['mean_capped']):.2f}" for m in ("HSRS", "RSRS", "AC")]
    _assert_in(f"it closes: HSRS {top[0]}, RSRS {top[1]}, AC {top[2]}")
    outside, changes = [], []
    for r in _csv(folder, "conventions.csv"):
        if r["convention"] != "authors":
            continue
        pm, psd = _paper()[("pinball", "" if r["threshold"] == "asymptotic" else r["threshold"], r["method"])]
        if abs(float(r["mean_capped"]) - float(pm)) > float(psd):
            outside.append((r["method"], r["threshold"]))
        if r["threshold"] != "asymptotic":
            changes.append(float(r["mean_capped"]) - float(r["headline_mean"]))
    assert outside == [("RSRS", "500")]
    assert max(changes) < 0
    _assert_in(f"{16 - len(outside)} of the 16 threshold cells match, and every asymptote", folder)
    r = _conv(folder, "RSRS", "500")
    _assert_in(f"RSRS at 500 steps ({float(r['mean_capped']):.2f} against 141 (S.D. 14.5))", folder)
    _assert_in(f"Every time falls by {min(-c for c in changes):.2f}-{max(-c for c in changes):.2f} episodes", folder)


def test_pinball_series_level_survivors():
    folder = "pinball_authors"
    thr = ("3000", "2000", "1000", "500")
    surv = {(t, a, b): _series_test(folder, t, a, b)["survives"] for t in thr
            for a, b in (("HSRS", "RSRS"), ("HSRS", "AC"), ("RSRS", "AC"), ("HSRS", "NRS"), ("RSRS", "NRS"))}
    assert [t for t in thr if surv[(t, "HSRS", "RSRS")] == "True"] == []
    assert [t for t in thr if surv[(t, "HSRS", "RSRS")] == "False"] == ["3000", "2000", "1000"]
    p = [_p(float(_series_test(folder, t, "HSRS", "RSRS")["p_welch"])) for t in thr]
    _assert_in(f"at no threshold over series (Welch p = {p[0]}, {p[1]}, {p[2]}, {p[3]})", folder)
    assert [t for t in thr if surv[(t, "HSRS", "AC")] == "True"] == ["1000", "500"]
    assert [t for t in thr if surv[(t, "RSRS", "AC")] == "True"] == ["1000"]
    assert all(surv[(t, m, "AC")] == "False" for t in ("3000", "2000") for m in ("HSRS", "RSRS"))
    h = _series_test(folder, "3000", "HSRS", "AC")
    _assert_in(f"(HSRS vs AC at 3000: Welch Holm p = {_g2(h['p_welch_holm'])}, mixed Holm p = "
               f"{_g2(h['p_mixed_holm'])})", folder)
    assert all(surv[(t, "HSRS", "NRS")] == "True" for t in thr)
    assert [t for t in thr if surv[(t, "RSRS", "NRS")] == "True"] == ["3000", "2000", "1000"]


def test_pinball_rsrs_without_the_unachievable_series():
    folder = "pinball_authors"
    s = _summary(folder, _job_of(folder, "rsrs"))
    flagged = {2, 6, 8}
    keep = {r["series"] for r in s["per_run"]} - flagged
    text = " ".join((RESULTS / folder / "report.md").read_text().split())
    assert "series 2 subgoal 1 at (0.8596, 0.3436): centre inside an obstacle" in text
    assert "Without series 2, 6, 8 (700 runs kept)" in text
    v = {t: _capped(s, t, series=keep) for t in ("3000", "500")}
    a = {t: _capped(s, t) for t in ("3000", "500")}
    f = lambda x: f"{x.mean():.2f} ({x.std(ddof=1):.2f})"  # noqa: E731
    hs = float(_ttt(folder, "HSRS", "3000")["mean_capped"])
    _assert_in(f"RSRS takes {f(v['3000'])} episodes to 3000 steps instead of {f(a['3000'])}, HSRS {hs:.2f}, and "
               f"{f(v['500'])} to 500 steps instead of {f(a['500'])}", folder)


def test_pinball_1_10_under_the_authors_convention():
    folder = "pinball_authors_1_10"
    changes = [float(r["mean_capped"]) - float(r["headline_mean"]) for r in _csv(folder, "conventions.csv")
               if r["convention"] == "authors" and r["threshold"] != "asymptotic"]
    assert max(changes) < 0
    _assert_in(f"every time to threshold falls, by {min(-c for c in changes):.2f}-{max(-c for c in changes):.2f} "
               "episodes", folder)
    h, a = _conv(folder, "HSRS", "3000"), _conv(folder, "AC", "3000")
    _assert_in(f"HSRS takes {float(h['mean_capped']):.2f} ({float(h['sd_capped']):.2f}) episodes against the "
               f"paper's 15.0 (32.7), and AC {float(a['mean_capped']):.2f} ({float(a['sd_capped']):.2f}) against "
               "51.7 (67.1)", folder)


# -- pick-and-place at the folded configuration (issue 23) ----------------------------------------
PICKPLACE = "pickplace_folded"
PICKPLACE_LABELS = {"none": "DDPG", "hsrs": "HSRS", "rsrs": "RSRS", "nrs": "NRS"}


def _pickplace_jobs():
    folder = RESULTS / PICKPLACE / "jobs"
    return sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []


@pytest.mark.parametrize("job", _pickplace_jobs())
def test_pickplace_folded_curve_row_is_the_jobs_test_success(job):
    """The README's per-epoch table row of each job is its summary's test success curve."""
    s = _summary(PICKPLACE, job)
    assert s["measured"] == "test_success_rate" and s["runs"] == 1
    row = " | ".join(f"{v:.2f}" for v in s["success_rate_curve"])
    _assert_in(f"| {PICKPLACE_LABELS[s['method']]} s{s['seed']} | {row} |", PICKPLACE)


def test_pickplace_folded_thresholds_asymptote_and_the_papers_numbers():
    """The sentence of epochs to each threshold, the asymptote and the paper's rows beside them."""
    paper = _paper()
    assert _pickplace_jobs(), f"docs/results/{PICKPLACE}/jobs holds no job"
    for job in _pickplace_jobs():
        s = _summary(PICKPLACE, job)
        label = PICKPLACE_LABELS[s["method"]]
        ttt = s["per_run"][0]["time_to_threshold"]
        epochs = " / ".join("never" if ttt[t] is None else str(ttt[t]) for t in ("0.2", "0.4", "0.6", "0.8"))
        _assert_in(f"{label} s{s['seed']}: {epochs} epochs", PICKPLACE)
        _assert_in(f"{label} s{s['seed']} {s['per_run'][0]['asymptotic_success_rate']:.2f}", PICKPLACE)
        theirs = " / ".join(paper[("pickplace", t, label)][0] for t in ("0.2", "0.4", "0.6", "0.8"))
        _assert_in(f"the paper's {label}: {theirs} epochs", PICKPLACE)
        _assert_in(f"the paper's {label} {paper[('pickplace', '', label)][0]}", PICKPLACE)


def test_pickplace_folded_epochs_in_the_authors_env_steps():
    """Our epochs to 0.2 / 0.4 in the authors' epochs of env steps (ours 40,000, theirs 6 x 50 x 50)."""
    ours = {}
    assert _pickplace_jobs(), f"docs/results/{PICKPLACE}/jobs holds no job"
    for job in _pickplace_jobs():
        s = _summary(PICKPLACE, job)
        assert s["train_env_steps_per_run"] == 40000 * s["epochs"]
        ttt = s["per_run"][0]["time_to_threshold"]
        ours[f"{PICKPLACE_LABELS[s['method']]} s{s['seed']}"] = " / ".join(
            "never" if ttt[t] is None else f"{ttt[t] * 40000 / 15000:.1f}" for t in ("0.2", "0.4"))
    for job, epochs in ours.items():
        _assert_in(f"{job} {epochs} of the authors' epochs", PICKPLACE)


# -- pick-and-place with agent.rollouts=async (issue 23) -------------------------------------------
ASYNC = "pickplace_folded_async"


def test_pickplace_async_check_curve_thresholds_and_time():
    """The async job's curve, its thresholds, the sync rows beside it and its time split, recomputed."""
    s = _summary(ASYNC, "hsrs_s0")
    assert s["method"] == "hsrs" and s["seed"] == 0 and _config_value(ASYNC, "hsrs_s0", "agent", "rollouts") == "async"
    _assert_in("| HSRS async s0 | " + " | ".join(f"{v:.2f}" for v in s["success_rate_curve"]) + " |", ASYNC)
    for job in ("hsrs_s0", "hsrs_s1"):
        sync = _summary(PICKPLACE, job)
        row = " | ".join(f"{v:.2f}" for v in sync["success_rate_curve"][:len(s["success_rate_curve"])])
        _assert_in(f"| HSRS s{sync['seed']} (sync) | {row} |", ASYNC)
    ttt = s["per_run"][0]["time_to_threshold"]
    _assert_in(f"HSRS async s0: {ttt['0.2']} / {ttt['0.4']} / {ttt['0.6']} epochs", ASYNC)
    t = s["time_s"]
    _assert_in(f"{s['wall_s']:.1f} s of wall time for {s['epochs']} epochs", ASYNC)
    _assert_in(f"the gradient steps took {t['learning']:.1f} s ({s['gradient_steps']:,} steps, "
               f"{1000 * t['learning'] / s['gradient_steps']:.1f} ms each)", ASYNC)
    _assert_in(f"storing {t['rollouts']:.1f} s, the test episodes {t['tests']:.1f} s", ASYNC)
    _assert_in(f"collecting, beside the gradient steps. So an epoch took **{(s['wall_s'] - t['actor_start']) / t['learning']:.2f}x "
               f"its\ngradient steps**".replace("\n", " "), ASYNC)
    _assert_in(f"rollout process spent {t['actor']:.1f} s", ASYNC)


# -- pick-and-place, NRS in the authors' form (issue 23) --------------------------------------------
NRS_AUTHORS = "pickplace_folded_nrs_authors"


def _epochs_to(s: dict, n: int) -> str:
    """Epochs to 0.2 / 0.4 / 0.6 / 0.8 within a curve's first ``n`` epochs ("never" where not)."""
    curve = s["success_rate_curve"][:n]
    first = [next((i + 1 for i, v in enumerate(curve) if v >= t), None) for t in (0.2, 0.4, 0.6, 0.8)]
    return " / ".join("never" if e is None else str(e) for e in first)


def test_pickplace_nrs_authors_rows_and_thresholds():
    """The authors'-form NRS job's curve and thresholds, beside the first epochs of the paper-form NRS,
    HSRS and DDPG jobs of the same seed, recomputed from the summaries."""
    job = "nrs_authors_s1"
    s = _summary(NRS_AUTHORS, job)
    assert s["method"] == "nrs" and _config_value(NRS_AUTHORS, job, "shaping", "variant") == "authors"
    n = len(s["success_rate_curve"])
    _assert_in(f"| NRS authors s{s['seed']} | " + " | ".join(f"{v:.2f}" for v in s["success_rate_curve"]) + " |",
               NRS_AUTHORS)
    _assert_in(f"NRS authors s{s['seed']}: {_epochs_to(s, n)} epochs", NRS_AUTHORS)
    for other, label in ((f"nrs_s{s['seed']}", "NRS (paper)"), (f"hsrs_s{s['seed']}", "HSRS"),
                         (f"none_s{s['seed']}", "DDPG")):
        o = _summary(PICKPLACE, other)
        assert _config_value(PICKPLACE, other, "shaping", "variant") == "paper"
        _assert_in(f"| {label} s{o['seed']} | " + " | ".join(f"{v:.2f}" for v in o["success_rate_curve"][:n]) + " |",
                   NRS_AUTHORS)
        _assert_in(f"{label} s{o['seed']}: {_epochs_to(o, n)} epochs", NRS_AUTHORS)


def test_pickplace_epochs_rebuilt_from_summaries_give_the_reports_times(tmp_path):
    """tools/epochs_from_summary.py: the committed jobs' rebuilt epochs.csv read back (as the report reads
    them) to each summary's curve, and their times to threshold are the committed time_to_threshold.csv's."""
    import importlib.util
    import sys

    from srs_torchrl.report import find_jobs, time_to_threshold

    spec = importlib.util.spec_from_file_location("epochs_from_summary", ROOT / "tools" / "epochs_from_summary.py")
    tool = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = tool
    spec.loader.exec_module(tool)
    tool.rebuild(RESULTS / PICKPLACE / "jobs", tmp_path)
    jobs = find_jobs([tmp_path])
    assert len(jobs) == len(_pickplace_jobs())
    means = {}
    for j in jobs:
        s = _summary(PICKPLACE, j.path.name)
        assert np.allclose(j.curve[0], s["success_rate_curve"], rtol=0, atol=5e-7)
        ttt = time_to_threshold(j.curve, j.reached_goal, [0.2, 0.4, 0.6, 0.8], 1, "success")[0]
        assert [None if np.isnan(t) else int(t) for t in ttt] == [s["per_run"][0]["time_to_threshold"][t]
                                                                  for t in ("0.2", "0.4", "0.6", "0.8")]
        means.setdefault(PICKPLACE_LABELS[s["method"]], []).append(np.where(np.isnan(ttt), s["epochs"], ttt))
    rows = {(r["threshold"], r["method"]): r for r in _csv(PICKPLACE, "time_to_threshold.csv")}
    for label, v in means.items():
        for k, t in enumerate(("0.2", "0.4", "0.6", "0.8")):
            assert float(rows[(t, label)]["mean_capped"]) == pytest.approx(np.mean([x[k] for x in v]))
