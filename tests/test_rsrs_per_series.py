"""docs/results/fourrooms_authors/rsrs_per_series.md agrees with the committed data it quotes.

Every number of that note is recomputed here from the committed job summaries
(``docs/results/fourrooms_authors/jobs/{1_fourrooms_hsrs,2_fourrooms_rsrs}_seed0/summary.json.gz``),
the shipped subgoal files (``srs_torchrl/data/fourrooms/{random,human}_subgoals.csv``), the map
(``FOURROOMS_LAYOUT`` in ``srs_torchrl/envs/fourrooms.py``, read from the source so that the test
does not import torch) and the paper's table (``srs_torchrl/data/paper/results.csv``), and looked
for in the note, formatted as written (whitespace collapsed). The authors' files quoted by the note
are transcribed below, with their repository, path and commit, and checked the same way.
"""
from __future__ import annotations

import ast
import csv
import gzip
import json
from collections import defaultdict
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
FOLDER = ROOT / "docs" / "results" / "fourrooms_authors"
DOC = FOLDER / "rsrs_per_series.md"
DATA = ROOT / "srs_torchrl" / "data" / "fourrooms"
PAPER = ROOT / "srs_torchrl" / "data" / "paper" / "results.csv"
RSRS_JOB, HSRS_JOB = "2_fourrooms_rsrs_seed0", "1_fourrooms_hsrs_seed0"
BUDGET = 1000  # episodes; a run that never reaches a threshold counts as the budget
START, GOAL = 0, 103  # conf/env/fourrooms.yaml: start 0 = (1, 1), goal = the last free cell = (11, 11)
HALLWAYS = {(3, 6): "hallway top-left/top-right", (6, 2): "hallway top-left/bottom-left",
            (7, 9): "hallway top-right/bottom-right", (10, 6): "hallway bottom-left/bottom-right"}

# takato86/subgoal-based-reward-shaping @ a72b71ff9d22e63e8d52a45406b0ccef19a5b0e3,
# fourroom/in/subgoals/fourrooms_random_subgoals.csv (header ",task_id,user_id,state"; all task 1):
# (user_id, state) in file order; load_subgoals groups by user_id and keeps the file order.
AUTHORS_RANDOM = [(0, 13), (0, 80), (1, 16), (1, 67), (2, 32), (2, 74), (3, 84), (3, 19), (4, 34),
                  (4, 21), (5, 34), (5, 55), (6, 67), (6, 36), (7, 17), (7, 69), (8, 34), (8, 79),
                  (9, 57), (9, 87)]
# the same repository and commit, fourroom/in/subgoals/fourrooms_human_subgoals.csv.
AUTHORS_HUMAN = [(2, 38), (2, 101), (3, 51), (3, 88), (4, 27), (4, 80), (6, 28), (6, 101), (7, 42),
                 (7, 87), (9, 51), (9, 88), (10, 25), (10, 62), (11, 51), (11, 88), (13, 25), (13, 62),
                 (12, 51), (12, 88)]
# takato86/analyze_result @ 148a7028993280c714e297f9ff00949b9acf9989,
# stats/csv/time_to_threshold_100_fourroom_subg_data.csv, columns STATIC-RANDOM and STATIC-HUMAN
# (100 rows each; the authors' own later runs, see the note).
AUTHORS_LATER_RANDOM_100 = [
    23, 31, 28, 32, 19, 23, 26, 18, 30, 13, 14, 10, 30, 28, 28, 20, 59, 17, 34, 5, 24, 32, 9, 31, 25,
    26, 16, 24, 26, 46, 17, 19, 23, 23, 11, 7, 41, 8, 19, 17, 50, 35, 31, 22, 24, 20, 26, 29, 24, 32,
    8, 24, 35, 13, 5, 32, 2, 26, 4, 10, 18, 6, 12, 22, 46, 7, 24, 37, 28, 25, 24, 40, 25, 36, 16, 19,
    12, 13, 18, 35, 28, 18, 12, 9, 24, 17, 12, 20, 31, 21, 28, 23, 8, 13, 18, 10, 27, 23, 16, 25]
AUTHORS_LATER_HUMAN_100 = [
    20, 9, 20, 15, 17, 7, 18, 11, 23, 19, 7, 18, 17, 33, 29, 15, 21, 27, 9, 26, 15, 4, 30, 17, 11, 6,
    22, 15, 19, 17, 38, 42, 6, 20, 19, 8, 8, 24, 8, 23, 39, 23, 22, 4, 28, 28, 6, 13, 17, 22, 37, 11,
    14, 28, 19, 17, 19, 18, 21, 19, 6, 19, 32, 25, 34, 17, 32, 18, 8, 7, 37, 20, 20, 35, 10, 4, 7, 28,
    7, 2, 5, 23, 22, 22, 15, 23, 15, 26, 24, 21, 27, 17, 19, 23, 35, 25, 23, 11, 13, 17]
# takato86/analyze_result @ d2a68e6e65ba80ac931949862a82d3dfcab85a9b, the same file: the same
# STATIC-RANDOM column, another STATIC-HUMAN column.
AUTHORS_LATER_HUMAN_100_D2A = [
    23, 29, 24, 12, 34, 21, 6, 16, 36, 7, 27, 35, 8, 16, 14, 22, 25, 11, 32, 11, 29, 6, 12, 16, 32, 32,
    18, 14, 21, 25, 18, 28, 11, 11, 16, 21, 29, 29, 17, 21, 22, 29, 20, 21, 3, 21, 13, 14, 13, 43, 29,
    25, 9, 16, 9, 9, 26, 24, 26, 19, 8, 22, 11, 21, 8, 30, 27, 11, 25, 20, 21, 9, 22, 22, 30, 30, 20,
    12, 18, 25, 6, 12, 23, 16, 19, 16, 32, 10, 15, 19, 15, 23, 16, 43, 3, 13, 26, 26, 29, 27]


# -- readers ---------------------------------------------------------------------------------
@lru_cache(maxsize=None)
def _doc() -> str:
    return " ".join(DOC.read_text().split())


def _assert_in(needle: str) -> None:
    needle = " ".join(needle.split())
    assert needle in _doc(), f"{DOC.name} does not contain {needle!r}"


@lru_cache(maxsize=None)
def _runs(job: str) -> tuple:
    with gzip.open(FOLDER / "jobs" / job / "summary.json.gz", "rt") as f:
        return tuple(json.load(f)["per_run"])


def _capped(value) -> int:
    return BUDGET if value is None else int(value)


def _by_series(job: str, thr: str) -> dict[int, np.ndarray]:
    out: dict[int, list[int]] = defaultdict(list)
    for r in _runs(job):
        out[int(r["series"])].append(_capped(r["time_to_threshold"][thr]))
    return {k: np.asarray(v, dtype=float) for k, v in sorted(out.items())}


def _all(job: str, thr: str, without: tuple[int, ...] = ()) -> np.ndarray:
    return np.asarray([_capped(r["time_to_threshold"][thr]) for r in _runs(job)
                       if int(r["series"]) not in without], dtype=float)


def _msd(x: np.ndarray) -> str:
    return f"{x.mean():.2f} ({x.std(ddof=1):.2f})"


def _series(path: Path) -> dict[int, list[int]]:
    rows = defaultdict(list)
    with path.open(newline="") as f:
        for r in csv.DictReader(f):
            rows[int(r["series"])].append((int(r["order"]), int(r["state"])))
    return {k: [s for _, s in sorted(v)] for k, v in sorted(rows.items())}


@lru_cache(maxsize=None)
def _cells() -> tuple[tuple[int, int], ...]:
    """(row, col) of each free cell, row-major, from FOURROOMS_LAYOUT in the env's source."""
    tree = ast.parse((ROOT / "srs_torchrl" / "envs" / "fourrooms.py").read_text())
    layout = next(node.value.value for node in tree.body if isinstance(node, ast.AnnAssign | ast.Assign)
                  and "FOURROOMS_LAYOUT" in [getattr(t, "id", None) for t in
                                             (node.targets if isinstance(node, ast.Assign) else [node.target])])
    rows = layout.strip("\n").splitlines()
    return tuple((i, j) for i, row in enumerate(rows) for j, ch in enumerate(row) if ch not in "w#")


@lru_cache(maxsize=None)
def _dist(source: int) -> dict[int, int]:
    cells = _cells()
    index = {c: s for s, c in enumerate(cells)}
    dist, queue = {source: 0}, [source]
    for s in queue:
        i, j = cells[s]
        for di, dj in ((1, 0), (0, 1), (-1, 0), (0, -1)):
            t = index.get((i + di, j + dj))
            if t is not None and t not in dist:
                dist[t] = dist[s] + 1
                queue.append(t)
    return dist


def _shortest() -> int:
    return _dist(START)[GOAL]


def _room(state: int) -> str:
    r, c = _cells()[state]
    if (r, c) in HALLWAYS:
        return HALLWAYS[(r, c)]
    vertical = "top" if (r <= 5 if c <= 5 else r <= 6) else "bottom"
    return f"{vertical}-{'left' if c <= 5 else 'right'}"


def _cell_text(state: int) -> str:
    r, c = _cells()[state]
    extra = _dist(START)[state] + _dist(state)[GOAL] - _shortest()
    return f"{state} ({r}, {c}) {_room(state)}, +{extra}"


def _detour(states: list[int]) -> int:
    path = [START, *states, GOAL]
    return sum(_dist(a)[b] for a, b in zip(path, path[1:])) - _shortest()


def rsrs_rows() -> list[str]:
    series = _series(DATA / "random_subgoals.csv")
    t100, t50 = _by_series(RSRS_JOB, "100"), _by_series(RSRS_JOB, "50")
    rows = []
    for k, states in series.items():
        rows.append(
            f"| {k} | {_cell_text(states[0])} | {_cell_text(states[1])} | {_detour(states)} | "
            f"{_msd(t100[k])} | {_msd(t50[k])} | {_all(RSRS_JOB, '100', (k,)).mean():.2f} | "
            f"{_all(RSRS_JOB, '50', (k,)).mean():.2f} |")
    return rows


def hsrs_rows() -> list[str]:
    series = _series(DATA / "human_subgoals.csv")
    t100, t50 = _by_series(HSRS_JOB, "100"), _by_series(HSRS_JOB, "50")
    return [f"| {k} | {_cell_text(s[0])} | {_cell_text(s[1])} | {_detour(s)} | {_msd(t100[k])} | "
            f"{_msd(t50[k])} |" for k, s in series.items()]


def _paper(method: str, thr: str) -> str:
    with PAPER.open() as f:
        for r in csv.DictReader(f):
            if (r["domain"], r["metric"], r["threshold"], r["method"]) == (
                    "fourrooms", "time_to_threshold_episodes", thr, method):
                return f"{r['mean']} (S.D. {r['sd']})"
    raise KeyError((method, thr))


# -- the tables ----------------------------------------------------------------------------
def test_rsrs_table_rows():
    rows = rsrs_rows()
    assert len(rows) == 10
    for row in rows:
        _assert_in(row)


def test_hsrs_table_rows():
    rows = hsrs_rows()
    assert len(rows) == 10
    for row in hsrs_rows():
        _assert_in(row)


def test_each_series_has_100_runs_and_every_run_reached_50_steps():
    for job in (RSRS_JOB, HSRS_JOB):
        assert {len(v) for v in _by_series(job, "50").values()} == {100}
        assert all(r["time_to_threshold"]["50"] is not None for r in _runs(job))
    _assert_in("10 series x 100 runs")
    _assert_in("every run of both jobs reached 50 steps, so capping changes nothing")


def test_pooled_numbers_and_the_paper():
    _assert_in(f"| all 10 | | | | {_msd(_all(RSRS_JOB, '100'))} | {_msd(_all(RSRS_JOB, '50'))} | | |")
    _assert_in(f"| paper | | | | {_paper('RSRS', '100')} | {_paper('RSRS', '50')} | | |")
    _assert_in(f"| all 10 | | | | {_msd(_all(HSRS_JOB, '100'))} | {_msd(_all(HSRS_JOB, '50'))} |")
    _assert_in(f"| paper | | | | {_paper('HSRS', '100')} | {_paper('HSRS', '50')} |")


def test_the_range_and_leave_out_claims():
    t100 = {k: v.mean() for k, v in _by_series(RSRS_JOB, "100").items()}
    t50 = {k: v.mean() for k, v in _by_series(RSRS_JOB, "50").items()}
    fastest = min(t100, key=t100.get)
    assert fastest == 0 and min(t50, key=t50.get) == 0
    se = _by_series(RSRS_JOB, "100")[0].std(ddof=1) / 10
    _assert_in(f"fastest series, 0, takes {t100[0]:.2f} episodes (standard error {se:.2f})")
    loo100 = [_all(RSRS_JOB, "100", (k,)).mean() for k in t100]
    loo50 = [_all(RSRS_JOB, "50", (k,)).mean() for k in t50]
    _assert_in(f"between {min(loo100):.2f} and {max(loo100):.2f} at 100 steps and between "
               f"{min(loo50):.2f} and {max(loo50):.2f} at 50")
    slow2 = tuple(sorted(t100, key=t100.get)[-2:])
    assert set(slow2) == {3, 6}
    _assert_in(f"Without both series 3 and 6, the two slowest at 100 steps, the mean is "
               f"{_all(RSRS_JOB, '100', slow2).mean():.2f} at 100 steps and "
               f"{_all(RSRS_JOB, '50', slow2).mean():.2f} at 50")
    _assert_in(f"no leave-one-out or leave-two-out mean at 100 steps drops below "
               f"{_all(RSRS_JOB, '100', slow2).mean():.2f}")
    # the order of the series
    order100 = sorted(t100, key=t100.get)
    assert order100[-2:] == [6, 3] and order100[-5:-2] == [1, 7, 5]
    assert order100[:3] == [0, 4, 2]
    _assert_in(f"series 3 and 6 are the two slowest ({t100[3]:.2f} and {t100[6]:.2f}). Series 1 "
               f"({t100[1]:.2f}) is fifth, just behind the detour-4 series 5 ({t100[5]:.2f}) and 7 "
               f"({t100[7]:.2f})")
    order50 = sorted(t50, key=t50.get)
    assert order50[-3:] == [3, 7, 1]
    _assert_in(f"At 50 steps, series 1, 7 and 3 are the three slowest ({t50[1]:.2f}, {t50[7]:.2f} "
               f"and {t50[3]:.2f})")
    series = _series(DATA / "random_subgoals.csv")
    assert [_detour(series[k]) for k in (0, 2)] == [0, 0] and sorted(_detour(s) for s in series.values())[:2] == [0, 0]
    assert _detour(series[4]) == 6 and _detour(series[5]) == _detour(series[7]) == 4
    assert {k for k in series if _detour(series[k]) >= 14} == {1, 3, 6}
    _assert_in("Taking them in order costs 14-20 extra moves")
    _assert_in(f"range {min(t100.values()):.2f}-{max(t100.values()):.2f} at 100 steps, "
               f"{min(t50.values()):.2f}-{max(t50.values()):.2f} at 50")
    # the gap of the pooled mean to the paper's, and its z against both standard errors
    m, sd = _all(RSRS_JOB, "100").mean(), _all(RSRS_JOB, "100").std(ddof=1)
    pm, psd = 18.7, 10.1
    assert _paper("RSRS", "100") == f"{pm} (S.D. {psd})"
    z = (m - pm) / np.sqrt(psd ** 2 / 1000 + sd ** 2 / 1000)
    _assert_in(f"{m - pm:.2f} episodes above the paper's mean (z = {z:.1f} with both standard errors")


def test_the_between_series_statistics():
    stats = pytest.importorskip("scipy.stats")
    for job, name in ((RSRS_JOB, "RSRS"), (HSRS_JOB, "HSRS")):
        for thr in ("100", "50"):
            res = stats.f_oneway(*_by_series(job, thr).values())
            p = f"{res.pvalue:.2g}" if res.pvalue >= 1e-4 else f"{res.pvalue:.0e}"
            _assert_in(f"{name}, {thr} steps: F = {res.statistic:.1f}, p = {p}")
    series = _series(DATA / "random_subgoals.csv")
    detour = [_detour(series[k]) for k in series]
    for thr in ("100", "50"):
        means = [v.mean() for v in _by_series(RSRS_JOB, thr).values()]
        rho, p = stats.spearmanr(detour, means)
        _assert_in(f"{thr} steps: rho = {rho:.2f} (p = {p:.2f})")


def test_the_hallway_split_of_hsrs():
    series = _series(DATA / "human_subgoals.csv")
    hall = tuple(k for k, s in series.items() if all(_cells()[x] in HALLWAYS for x in s))
    room = tuple(k for k in series if k not in hall)
    assert hall == (3, 9, 10, 11, 12, 13) and room == (2, 4, 6, 7)
    for thr in ("100", "50"):
        _assert_in(f"{thr} steps: {_all(HSRS_JOB, thr, room).mean():.2f} (series with both subgoals in "
                   f"hallways) vs {_all(HSRS_JOB, thr, hall).mean():.2f} (the others)")
    rand = _series(DATA / "random_subgoals.csv")
    assert not any(_cells()[x] in HALLWAYS for s in rand.values() for x in s)
    _assert_in("none of the 20 random subgoal cells is a hallway")
    assert sum(c in HALLWAYS for c in _cells()) == 4 and len(_cells()) == 104
    _assert_in("Only 4 of the 104 free cells are hallways")
    h100 = {k: v.mean() for k, v in _by_series(HSRS_JOB, "100").items()}
    _assert_in(f"The hallway series take {min(h100[k] for k in hall):.2f}-{max(h100[k] for k in hall):.2f} "
               "episodes each")
    r100 = {k: v.mean() for k, v in _by_series(RSRS_JOB, "100").items()}
    no_hall = [("HSRS", k, h100[k]) for k in room] + [("RSRS", k, r100[k]) for k in rand]
    assert len(no_hall) == 14
    _assert_in("There are 14 series without a hallway cell (4 HSRS, 10 RSRS)")
    under = [x for x in no_hall if x[2] < 20]
    assert [x[:2] for x in under] == [("HSRS", 7)]
    _assert_in(f"Only one of them is under 20 episodes: HSRS series 7 ({under[0][2]:.2f})")
    near = {c for hr, hc in HALLWAYS for c in ((hr + 1, hc), (hr - 1, hc), (hr, hc + 1), (hr, hc - 1))}
    assert [_cells()[x] for x in series[7]] == [(5, 2), (10, 5)] and all(_cells()[x] in near for x in series[7])
    _assert_in("the pooled means are "
               f"{_all(HSRS_JOB, '100', room).mean():.2f} for the hallway series and "
               f"{_all(HSRS_JOB, '100', hall).mean():.2f} for the others")
    # every human subgoal lies on a shortest path, in order
    assert all(_detour(s) == 0 for s in series.values())


def test_the_cells_near_the_start_and_the_goal():
    series = _series(DATA / "random_subgoals.csv")
    near_start = sorted((_dist(START)[x], x) for s in series.values() for x in s)
    assert [x for _, x in near_start[:3]] == [21, 13, 32]
    assert [_dist(START)[x] for x in (21, 13, 32)] == [3, 4, 4]
    assert 21 in series[4] and 13 in series[0] and 32 in series[2]
    near_goal = sorted((_dist(x)[GOAL], x) for s in series.values() for x in s)
    assert [x for _, x in near_goal[:2]] == [80, 79] and [d for d, _ in near_goal[:2]] == [4, 5]
    assert 80 in series[0] and 79 in series[8]
    _assert_in("(3, 2) in series 4 is 3 moves from it, (2, 4) in series 0 and (4, 2) in series 2 are 4 moves")
    _assert_in("(9, 9) in series 0 is 4 moves from it, (9, 8) in series 8 is 5")


def test_the_eta_grids_do_not_close_the_gap():
    import re
    def grid(folder):
        for job in sorted((ROOT / "docs" / "results" / folder / "jobs").glob("*_fourrooms_rsrs_seed0")):
            cfg = (job / "config.yaml").read_text()
            eta = float(re.search(r"^shaping:\n(?:  .*\n)*?  eta: (\S+)", cfg, re.M).group(1))
            with gzip.open(job / "summary.json.gz", "rt") as f:
                runs = json.load(f)["per_run"]
            t = {thr: np.mean([_capped(r["time_to_threshold"][thr]) for r in runs]) for thr in ("100", "50")}
            yield eta, t
    tpa = dict(grid("eta_grid_fourrooms_authors_tpa"))
    zero = dict(grid("eta_grid_fourrooms_authors"))
    assert sorted(tpa) == sorted(zero) == [0.01, 0.1, 1.0, 10.0, 100.0]
    _assert_in(f"RSRS at eta 0.1 with the authors' never-zeroed terminal potential takes "
               f"{tpa[0.1]['100']:.2f} episodes to reach 100 steps and {tpa[0.1]['50']:.2f} to reach 50")
    lowest = min([(t["100"], "tpa", e) for e, t in tpa.items()] + [(t["100"], "zero", e) for e, t in zero.items()])
    assert lowest[1:] == ("tpa", 1.0)
    _assert_in(f"is {lowest[0]:.2f} (eta 1, the authors' terminal potential)")
    assert abs(zero[0.1]["100"] - _all(RSRS_JOB, "100").mean()) < 1e-9  # the same job's numbers


def test_the_map_facts():
    assert _cells()[START] == (1, 1) and _cells()[GOAL] == (11, 11) and _shortest() == 20
    on_path = sum(_dist(START)[s] + _dist(s)[GOAL] == 20 for s in range(len(_cells())))
    _assert_in(f"{on_path} of the 104 free cells lie on some shortest path")
    # the authors' stored ConstFourrooms goal, state 62
    assert _cells()[62] == (7, 9)
    d = [_dist(62)[s] for s in range(len(_cells())) if s != 62]
    _assert_in(f"{np.mean(d):.1f} moves on average (at most {max(d)})")


# -- the authors' files ----------------------------------------------------------------------
def test_shipped_random_series_are_the_authors_file():
    ours = _series(DATA / "random_subgoals.csv")
    theirs: dict[int, list[int]] = defaultdict(list)
    for user, state in AUTHORS_RANDOM:
        theirs[user].append(state)
    assert ours == dict(theirs)
    with (DATA / "random_subgoals.csv").open(newline="") as f:
        for r in csv.DictReader(f):
            assert _cells()[int(r["state"])] == (int(r["row"]), int(r["col"]))
    _assert_in("identical, series by series and in order")


def test_shipped_human_series_are_the_authors_file():
    ours = _series(DATA / "human_subgoals.csv")
    theirs: dict[int, list[int]] = defaultdict(list)
    for user, state in AUTHORS_HUMAN:
        theirs[user].append(state)
    assert ours == dict(sorted(theirs.items()))


def test_the_authors_later_runs():
    assert len(AUTHORS_LATER_RANDOM_100) == len(AUTHORS_LATER_HUMAN_100) == len(AUTHORS_LATER_HUMAN_100_D2A) == 100
    r, h, h2 = (np.asarray(x, float) for x in (AUTHORS_LATER_RANDOM_100, AUTHORS_LATER_HUMAN_100,
                                              AUTHORS_LATER_HUMAN_100_D2A))
    _assert_in(f"STATIC-RANDOM {_msd(r)}")
    _assert_in(f"STATIC-HUMAN {_msd(h)}")
    _assert_in(f"{_msd(h2)} in the other stored version")
    se = r.std(ddof=1) / 10
    _assert_in(f"standard error {se:.2f}")
    ours = _all(RSRS_JOB, "100").mean()
    _assert_in(f"The paper's 18.7 is {(r.mean() - 18.7) / se:.1f} of their standard errors below their "
               f"{r.mean():.2f}; our {ours:.2f} is {(ours - r.mean()) / se:.1f} above it")
    _assert_in(f"({r.mean():.2f} vs {h.mean():.2f} on 100 runs)")
