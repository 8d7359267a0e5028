"""``python -m srs_torchrl.report DIR [DIR ...] [--out OUT]``: the paper's tables for your runs.

Reads every job directory under the given directories (a job directory holds ``config.yaml``,
``summary.json`` and ``episodes.csv`` (four-rooms, pinball: steps per episode) or ``epochs.csv``
(pick-and-place: test success rate per epoch), as ``srs_torchrl.train`` writes them), pools the
runs of jobs with the same domain, method and eta, and writes into ``OUT`` (default: ``report/``
in the first directory):

* ``report.md``: time to threshold and asymptotic performance, mean (S.D.), in the paper's
  layout beside the paper's own numbers. The paper's tables count a run that never reached a
  threshold as the budget (1000 episodes on four-rooms, 250 on pinball, 200 epochs on
  pick-and-place: NRS "200 (0)"), so the comparison table does too, with the count of such runs;
  the means over the runs that reached it follow in a second, labelled table. One-way ANOVA and
  pairwise Student's t-tests (Holm-Bonferroni adjusted, as the paper's four-rooms analysis; raw
  p as its pinball analysis) on those same capped values, beside pairwise log-rank tests with the
  never-reaching runs censored; the same ANOVA and t-tests on the reached-only sample. A test
  that cannot be made is named with its reason; no method leaves a family silently;
* ``time_to_threshold.csv``, ``asymptotic.csv``, ``tests.csv``: the same numbers as tables;
* ``learning_curves.png``, ``kaplan_meier.png``, ``eta_grid.png`` (when etas differ),
  ``subgoals_fourrooms.png`` (the cells of the subgoal series used);
* for episode domains (:mod:`srs_torchrl.report_sections`): the tables under the other scoring
  convention (``conventions.csv``; ``--convention`` picks the headline one), series-level tests
  (``series_tests.csv``), interquartile means with stratified bootstrap intervals (``robust.csv``,
  ``performance_profile_<env>.png``) and the subgoals that cannot be achieved, with the conditions
  re-scored without their series.

Every number is computed from the jobs' ``episodes.csv``/``epochs.csv`` files; ``summary.json``
only marks a directory as a finished job. Episode domains: time to threshold = first episode whose
smoothed length is ``<=`` the threshold (the paper's rule: average, then threshold; without
smoothing the episode must have reached the goal, so that a time limit below the threshold never
counts); asymptotic = mean steps over the last ``asymptotic_window`` episodes. Epoch domains:
first epoch whose test success rate is ``>=`` the threshold; asymptotic = mean test success
rate over the last ``asymptotic_window`` epochs (the paper: 190-200).

The paper's numbers are shown beside a method run with the paper's eta (and beside the base
learner). A job that declares the preset it reproduces (``reproduces: authors`` in its config,
as ``experiment=fourrooms_authors`` sets) gets them at another eta too, marked with a dagger
and the paper's eta in a footnote.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from srs_torchrl.metrics.statistics import kaplan_meier, logrank_tests, one_way_anova, pairwise_t_tests
from srs_torchrl.report_sections import profile_figure, render_sections, write_section_tables

__all__ = ["Job", "MEASURES", "Measure", "find_jobs", "build_report", "job_method", "main", "PAPER_METHOD_NAMES"]

#: How the paper names our shaping choices, per domain (``none`` is the base learner).
PAPER_METHOD_NAMES = {
    "fourrooms": {"hsrs": "HSRS", "rsrs": "RSRS", "none": "SARSA", "nrs": "NRS", "nrs_authors": "NRS (authors')",
                  "nrs_entry_bonus": "NRS (entry bonus)"},
    "pinball": {"hsrs": "HSRS", "rsrs": "RSRS", "none": "AC", "nrs": "NRS", "nrs_authors": "NRS (authors')",
                "nrs_entry_bonus": "NRS (entry bonus)"},
    # the paper's DDPG row is DDPG + HER (the authors' her_rs); a job with agent.her=none is its own condition
    "pickplace": {"hsrs": "HSRS", "rsrs": "RSRS", "none": "DDPG", "nrs": "NRS", "hsrs_noher": "HSRS (no HER)",
                  "rsrs_noher": "RSRS (no HER)", "none_noher": "DDPG (no HER)", "nrs_noher": "NRS (no HER)"},
}
METHOD_ORDER = ["hsrs", "rsrs", "none", "nrs", "nrs_authors", "nrs_entry_bonus", "hsrs_noher", "rsrs_noher",
                "none_noher", "nrs_noher"]


def paper_method(method: str) -> str:
    """The paper's method a condition is compared with: NRS in another form (``nrs_authors``,
    ``shaping.variant=authors``; ``nrs_entry_bonus``) is compared with the paper's NRS row."""
    return "nrs" if method.startswith("nrs_") else method
#: The eta of the paper's tables per domain: the paper's numbers are shown beside ours for jobs
#: run with it (and for the base learner), or for jobs that declare a reproduction preset
#: (``reproduces`` in their config), marked.
PAPER_ETA = {"fourrooms": {"hsrs": 0.01, "rsrs": 0.01, "nrs": 0.01},
             "pinball": {"hsrs": 100.0, "rsrs": 100.0, "nrs": 100.0},
             "pickplace": {"hsrs": 1.0, "rsrs": 1.0, "nrs": 1.0}}


@dataclass(frozen=True)
class Measure:
    """What a domain's curve is, and how the paper's table reads it."""

    unit: str  # the x axis: episode | epoch
    name: str  # the y axis
    lower_is_better: bool
    ttt_metric: str  # metric names in the paper's results.csv
    asym_metric: str
    yscale: str


#: Episode-budget domains log steps per episode; epoch-budget ones (pick-and-place) the test success rate.
MEASURES = {
    "steps": Measure("episode", "steps", True, "time_to_threshold_episodes", "asymptotic_steps", "log"),
    "success": Measure("epoch", "test success rate", False, "time_to_threshold_epochs", "asymptotic_success_rate",
                       "linear"),
    # Gymnasium jobs (env=gym; srs_torchrl.metrics.levels): smoothed per-episode return, success or length
    "return": Measure("episode", "return", False, "time_to_threshold_episodes", "asymptotic_return", "linear"),
    "episode_success": Measure("episode", "success rate", False, "time_to_threshold_episodes", "asymptotic_success",
                               "linear"),
    "episode_steps": Measure("episode", "steps", True, "time_to_threshold_episodes", "asymptotic_steps", "log"),
}


@dataclass
class Job:
    path: Path
    env: str
    method: str
    eta: float
    cfg: dict
    curve: np.ndarray  # [runs, episodes]: steps per episode | [runs, epochs]: test success rate
    reached_goal: np.ndarray  # [runs, episodes] bool (epochs: all True)
    series: np.ndarray  # [runs]
    measure: str = "steps"  # a key of MEASURES


def _read_curves(path: Path, length: int, index: str, value: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``[runs, length]`` of column ``value`` by run and ``index`` (1-based: episode or epoch),
    whether each episode reached the goal (``terminated``; epoch logs: always), and each run's series."""
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    run = np.array([int(r["run"]) for r in rows])
    at = np.array([int(r[index]) for r in rows]) - 1
    n = run.max() + 1 if rows else 0
    curve = np.full((n, length), np.nan)
    goal = np.ones((n, length), dtype=bool)
    series = np.full(n, -1)
    curve[run, at] = [float(r[value]) for r in rows]
    goal[run, at] = [r.get("terminated", "1") == "1" for r in rows]
    series[run] = [int(r["series"]) for r in rows]
    return curve, goal, series


def job_method(shaping: dict) -> str:
    """A job's condition: its shaping's name, with NRS's form where it is not the paper's
    (``nrs_authors``, ``nrs_entry_bonus``)."""
    variant = shaping.get("variant", "paper") or "paper"
    return f"nrs_{variant}" if shaping["name"] == "nrs" and variant != "paper" else shaping["name"]


def find_jobs(paths: list[str | Path]) -> list[Job]:
    """Every finished job directory under ``paths``."""
    jobs = []
    for root in paths:
        root = Path(root)
        if not root.exists():
            raise ValueError(f"{root}: no such directory")
        for summary in sorted(root.rglob("summary.json")):
            d = summary.parent
            if not (d / "config.yaml").is_file():
                continue
            cfg = yaml.safe_load((d / "config.yaml").read_text())
            env_name = cfg["env"]["name"]
            if (d / "episodes.csv").is_file() and env_name == "gym":  # one domain per task and learner
                from srs_torchrl.metrics.levels import read_level_curves

                name = "episodes.csv"
                curve, goal, series, measure = read_level_curves(d / name, cfg)
                env_name = f"{cfg['env']['id']}_{cfg['agent']['name']}"  # a file-name-safe domain name
            elif (d / "episodes.csv").is_file():
                measure, name = "steps", "episodes.csv"
                curve, goal, series = _read_curves(d / name, int(cfg["episodes"]), "episode", "steps")
            elif (d / "epochs.csv").is_file():
                measure, name = "success", "epochs.csv"
                # the rate the job summarised: test episodes, or training ones where it ran none
                column = json.loads(summary.read_text()).get("measured", "test_success_rate")
                curve, goal, series = _read_curves(d / name, int(cfg["epochs"]), "epoch", column)
            else:
                continue
            if np.isnan(curve).any():
                raise ValueError(f"{d}: {name} is incomplete (a run lacks some {MEASURES[measure].unit}s)")
            sh = cfg["shaping"]
            method = job_method(sh)
            if measure == "success" and (cfg.get("agent") or {}).get("her") == "none":
                method += "_noher"  # DDPG without hindsight replay (jobs from before agent.her: unchanged)
            jobs.append(Job(d, env_name, method, float(sh.get("eta", 0.0)), cfg, curve, goal, series,
                            measure))
    if not jobs:
        raise ValueError("no finished job (config.yaml + summary.json + episodes.csv or epochs.csv) under "
                         f"{list(map(str, paths))}")
    return jobs


def time_to_threshold(curve: np.ndarray, goal: np.ndarray, thresholds, window: int,
                      measure: str = "steps") -> np.ndarray:
    """``[runs, len(thresholds)]``: the first episode (1-based) with smoothed steps ``<=`` the
    threshold (``steps``; without smoothing, one that reached the goal), or the first epoch with
    a test success rate ``>=`` the threshold (``success``), as ``summary.json``; NaN where never."""
    import torch

    if measure in ("return", "episode_success", "episode_steps"):  # Gymnasium jobs: smoothed, then the level
        from srs_torchrl.metrics.levels import time_to_level

        return time_to_level(torch.from_numpy(curve), thresholds, window, measure != "episode_steps").numpy()
    if measure == "success":
        from srs_torchrl.metrics.success import epochs_to_success

        return epochs_to_success(torch.from_numpy(curve), thresholds).numpy()
    from srs_torchrl.metrics.performance import time_to_threshold as ttt

    return ttt(torch.from_numpy(curve), thresholds, window, torch.from_numpy(goal)).numpy()


def _paper_numbers() -> dict:
    path = resources.files("srs_torchrl") / "data" / "paper" / "results.csv"
    table = {}
    with path.open() as f:
        for r in csv.DictReader(f):
            table[(r["domain"], r["metric"], r["threshold"], r["method"])] = (float(r["mean"]), float(r["sd"]))
    return table


def _fmt(mean, sd, digits=2) -> str:
    if mean is None or (isinstance(mean, float) and math.isnan(mean)):
        return "-"
    s = f"{mean:.{digits}f}"
    if sd is not None and not math.isnan(sd):
        s += f" ({sd:.{digits}f})"
    return s


def _mean_sd(x: np.ndarray) -> tuple[float, float]:
    x = x[np.isfinite(x)]
    if not x.size:
        return math.nan, math.nan
    return float(x.mean()), float(x.std(ddof=1)) if x.size > 1 else math.nan


#: Settings added to an agent after jobs were run, with the value that every job made before the key
#: existed ran with: a job whose config lacks the key pools with jobs that state that value, and is
#: refused beside any other. (agent.rollouts, c38cb9d: before it every DDPG job collected ``sync``.)
ADDED_AGENT_SETTINGS = {"ddpg": {"rollouts": "sync"}}


def _agent_settings(cfg: dict) -> dict | None:
    """A job's agent config, with the :data:`ADDED_AGENT_SETTINGS` it predates filled in."""
    agent = cfg.get("agent")
    if not isinstance(agent, dict):
        return agent
    return {**ADDED_AGENT_SETTINGS.get(agent.get("name"), {}), **agent}


def _conditions(jobs: list[Job]) -> dict[tuple[str, str], list[Job]]:
    """Jobs pooled by (env, condition label); the label adds eta where one method has several."""
    etas: dict[tuple[str, str], set] = {}
    for j in jobs:
        etas.setdefault((j.env, j.method), set()).add(j.eta)
    out: dict[tuple[str, str], list[Job]] = {}
    for j in jobs:
        label = PAPER_METHOD_NAMES.get(j.env, {}).get(j.method, j.method)
        if len(etas[(j.env, j.method)]) > 1:
            label += f" eta={j.eta:g}"
        out.setdefault((j.env, label), []).append(j)
    # Pooled runs must be the same condition: a setting that changes what is learned but is not in
    # the label (the terminal potential, the agent's settings) may not differ within a group.
    for (env, label), js in out.items():
        for what, of in (("shaping.terminal_potential", lambda c: (c.get("shaping") or {}).get("terminal_potential")),
                         ("agent", _agent_settings)):
            seen = {json.dumps(of(j.cfg), sort_keys=True, default=str) for j in js}
            if len(seen) > 1:
                raise ValueError(f"{env}/{label}: the jobs differ in {what} ({', '.join(str(j.path) for j in js)}); "
                                 f"report them separately (one report per setting)")

    def key(item):
        (env, label), js = item
        m = js[0].method
        return env, METHOD_ORDER.index(m) if m in METHOD_ORDER else 99, js[0].eta

    return dict(sorted(out.items(), key=key))


def _headline_convention(env: str, groups: dict, convention: str | None) -> str | None:
    """The scoring convention of a domain's tables: ``convention`` (the CLI's), else the jobs' own
    ``env.metrics.convention`` (``ours`` for jobs from before the key), which must agree."""
    if convention is not None:
        return convention
    declared = {(j.cfg["env"]["metrics"].get("convention") or "ours") for js in groups.values() for j in js}
    if len(declared) > 1:
        raise ValueError(f"{env}: the jobs were scored under different conventions {sorted(declared)}: "
                         "give --convention to score them alike")
    return declared.pop()


def build_report(jobs: list[Job], convention: str | None = None) -> dict:
    """All tables and tests, as plain Python structures (see ``write_report``).

    ``convention`` (``ours`` | ``authors``, episode domains) scores every job by that rule
    (:mod:`srs_torchrl.metrics.conventions`); by default, by the jobs' ``env.metrics.convention``.
    Every other convention the domain knows is scored beside it (``dom["conventions"]``).
    """
    import torch

    from srs_torchrl.metrics.conventions import SCORING_RULES, scoring_rule
    from srs_torchrl.report_sections import add_sections

    paper = _paper_numbers()
    report = {"domains": {}}
    conds = _conditions(jobs)
    for env in sorted({j.env for j in jobs}):
        groups = {label: js for (e, label), js in conds.items() if e == env}
        first = groups[next(iter(groups))][0]
        m = first.cfg["env"]["metrics"]
        thresholds, window = list(m["thresholds"]), int(m["smoothing"])
        asym_window = int(m["asymptotic_window"])
        measure = MEASURES[first.measure]
        rule = None
        if first.measure == "steps":
            rule = scoring_rule(env, m, _headline_convention(env, groups, convention))
            window = rule.smoothing
        elif convention not in (None, "ours"):
            raise ValueError(f"--convention {convention}: {env} is scored by epochs, under our rule only")
        dom = {"thresholds": thresholds, "smoothing": window, "measure": first.measure, "methods": {}, "tests": [],
               "convention": rule.name if rule else "ours",
               "rule": rule.describe(int(first.cfg["episodes"])) if rule else None}
        ttt_by, asym_by = {}, {}
        for label, js in groups.items():
            curve = np.concatenate([j.curve for j in js])
            goal = np.concatenate([j.reached_goal for j in js])
            horizon = curve.shape[1]
            w = min(asym_window, horizon)
            if rule is None:
                ttt = time_to_threshold(curve, goal, thresholds, window, first.measure)
                asym = curve[:, -w:].mean(1)
            else:
                ttt = rule.time_to_threshold(torch.from_numpy(curve), torch.from_numpy(goal), thresholds).numpy()
                asym = rule.asymptotic(torch.from_numpy(curve)).numpy()
            ttt_by[label], asym_by[label] = ttt, asym
            method = js[0].method
            paper_name = PAPER_METHOD_NAMES.get(env, {}).get(paper_method(method))
            declared = {j.cfg.get("reproduces") for j in js}
            reproduces = declared.pop() if len(declared) == 1 else None  # every pooled job declares the same
            paper_eta = None  # the paper's eta, where it differs from ours and the paper's numbers are shown
            base = paper_method(method)
            if method != "none" and not math.isclose(js[0].eta, PAPER_ETA.get(env, {}).get(base, math.nan)):
                if reproduces is None:
                    paper_name = None  # not the paper's setting: no paper number to compare with
                else:  # a declared reproduction (the authors' code values): the paper's numbers, marked
                    paper_eta = PAPER_ETA.get(env, {}).get(base)
            dom["methods"][label] = {
                "method": method, "eta": js[0].eta, "jobs": [str(j.path) for j in js], "runs": curve.shape[0],
                "horizon": horizon, "unit": measure.unit, "reproduces": reproduces, "paper_eta": paper_eta,
                "asymptotic_window": f"{measure.unit}s {horizon - w + 1}-{horizon}" if rule is None
                else rule.window_label(horizon),
                "curve_mean": curve.mean(0), "curve_sem": curve.std(0, ddof=1) / math.sqrt(curve.shape[0])
                if curve.shape[0] > 1 else np.zeros(horizon),
                "ttt": {
                    f"{thr:g}": {
                        "mean_sd": _mean_sd(ttt[:, i]), "never": int(np.isnan(ttt[:, i]).sum()),
                        "capped": _mean_sd(np.where(np.isnan(ttt[:, i]), float(horizon), ttt[:, i])),
                        "paper": paper.get((env, measure.ttt_metric, f"{thr:g}", paper_name)),
                    }
                    for i, thr in enumerate(thresholds)
                },
                "asymptotic": {"mean_sd": _mean_sd(asym),
                               "paper": paper.get((env, measure.asym_metric, "", paper_name))},
                "ttt_raw": ttt, "asym_raw": asym, "curve_raw": curve, "goal_raw": goal,
                "series_raw": np.concatenate([j.series for j in js]),
            }
        for i, thr in enumerate(thresholds):
            g = {label: ttt_by[label][:, i] for label in groups}
            # the paper's sample: a never-reaching run counts as its condition's budget
            capped = {label: np.where(np.isnan(v), float(dom["methods"][label]["horizon"]), v)
                      for label, v in g.items()}
            horizon = max(v["horizon"] for v in dom["methods"].values())
            dom["tests"].append({
                "threshold": thr,
                "anova": one_way_anova(capped),
                "t_tests": pairwise_t_tests(capped, correction="holm"),
                "logrank": logrank_tests(g, horizon),
                "anova_reached": one_way_anova(g),
                "t_tests_reached": pairwise_t_tests(g, correction="holm"),
            })
        dom["asymptotic_tests"] = {"anova": one_way_anova(asym_by), "t_tests": pairwise_t_tests(asym_by, "holm")}
        others = {} if rule is None else {
            name: r for name, r in {"ours": scoring_rule(env, m, "ours"), **SCORING_RULES.get(env, {})}.items()
            if name != rule.name}
        add_sections(dom, env, groups, others)
        report["domains"][env] = dom
    return report


def _p(x) -> str:
    return "-" if x is None else (f"{x:.3g}" if x >= 1e-4 else f"{x:.1e}")


def _paper_cell(pair, marked: bool) -> str:
    """The paper's mean (S.D.); a dagger where it was measured at another eta than ours."""
    if not pair:
        return "-"
    return _fmt(*pair) + (" †" if marked else "")


def _ttt_table(dom: dict, ours, paper: bool = True) -> list[str]:
    """Markdown rows: a threshold per row, ``ours(cell)`` (and the paper's number) per method."""
    labels = list(dom["methods"])
    per = 2 if paper else 1
    head = " | ".join(f"{lab} | paper" if paper else lab for lab in labels)
    lines = [f"| Thres. | {head} |", "|---" * (1 + per * len(labels)) + "|"]
    for thr in dom["thresholds"]:
        cells = []
        for lab in labels:
            m = dom["methods"][lab]
            t = m["ttt"][f"{thr:g}"]
            cells.append(ours(t))
            if paper:
                cells.append(_paper_cell(t["paper"], m["paper_eta"] is not None))
        lines.append(f"| {thr:g} | " + " | ".join(cells) + " |")
    return lines


def _paper_footnote(dom: dict) -> list[str]:
    """The dagger's meaning, for the methods whose paper numbers come from another eta."""
    marked = [(lab, m) for lab, m in dom["methods"].items() if m["paper_eta"] is not None]
    if not marked:
        return []
    what = "; ".join(f"{lab}: ours eta {m['eta']:g} (`reproduces: {m['reproduces']}`), the paper's eta "
                     f"{m['paper_eta']:g}" for lab, m in marked)
    return ["", "† The paper's number, shown because these runs declare the preset they reproduce, at another "
            f"eta than the paper's text: {what}."]


def _never(t: dict) -> str:
    return f" [{t['never']}]" if t["never"] else ""


def _tests_rows(dom: dict, anova_key: str, t_key: str, logrank: bool) -> list[str]:
    """One row per threshold and pair: ANOVA (on the first), Student's t, raw and Holm p (, log-rank p)."""
    cols = ["Thres.", "ANOVA F", "ANOVA p", "pair", "t", "p", "p (Holm)"] + (["log-rank p"] if logrank else [])
    lines = ["| " + " | ".join(cols) + " |", "|---" * len(cols) + "|"]
    for t in dom["tests"]:
        an = t[anova_key]
        for k, (tt, lr) in enumerate(zip(t[t_key], t["logrank"])):
            head = [f"{t['threshold']:g}", "-" if an["F"] is None else f"{an['F']:.3g}", _p(an["p"])] if k == 0 \
                else ["", "", ""]
            row = head + [f"{tt['a']} vs {tt['b']}", "-" if tt["t"] is None else f"{tt['t']:.3g}", _p(tt["p"]),
                          _p(tt.get("p_adjusted"))] + ([_p(lr["p"])] if logrank else [])
            lines.append("| " + " | ".join(row) + " |")
    return lines


def _untested(where: str, anova: dict, pairs: list[dict], kind: str = "t-test") -> list[str]:
    """Bullets naming each test that could not be made, with its reason (``note``)."""
    out = [f"- {where}: {anova['note']}"] if anova and anova.get("note") else []
    out += [f"- {where}, {r['a']} vs {r['b']} ({kind}): {r['note']}" for r in pairs if r.get("note")]
    return out


def _untested_block(lines: list[str], heading: str) -> list[str]:
    if not lines:
        return []
    return ["", f"{heading} (an untestable pair counts as p = 1 in its Holm family):", "", *lines]


def render_markdown(report: dict) -> str:
    lines = ["# Report", ""]
    for env, dom in report["domains"].items():
        methods = dom["methods"]
        labels = list(methods)
        measure = MEASURES[dom["measure"]]
        unit = measure.unit
        budgets = sorted({m["horizon"] for m in methods.values()})
        budget = " / ".join(f"{b}" for b in budgets) + f" {unit}s"
        lines += [f"## {env}", "", "Runs pooled per method: " + ", ".join(
            f"{lab} {m['runs']} runs x {m['horizon']} {unit}s (eta {m['eta']:g})" for lab, m in methods.items()), ""]
        sm = f" after a {dom['smoothing']}-episode moving average" if dom["smoothing"] > 1 else ""
        if measure.lower_is_better:
            what = f"{unit}s until the steps per episode fall to the threshold{sm}"
        else:
            what = f"{unit}s until the {measure.name} reaches the threshold{sm}"
        if dom.get("rule"):
            who = {"ours": "our convention", "authors": "the authors' convention"}.get(dom["convention"],
                                                                                     dom["convention"])
            lines += [f"Scoring: {who} ({dom['rule']}).", ""]
        lines += [f"### Time to threshold ({what}), mean (S.D.); ours [never reached] | paper", "",
                  f"Sample: all runs, a run that never reached the threshold counted as the budget ({budget}), "
                  "the paper's convention; [n]: how many runs never reached it.", ""]
        lines += _ttt_table(dom, lambda t: _fmt(*t["capped"]) + _never(t))
        lines += _paper_footnote(dom)
        lines += ["", "### Time to threshold over the runs that reached it, mean (S.D.) [never reached]", "",
                  "Sample: only the runs that reached the threshold (not the paper's convention: no paper column).",
                  ""]
        lines += _ttt_table(dom, lambda t: _fmt(*t["mean_sd"]) + _never(t), paper=False)
        lines += ["", f"### Asymptotic performance ({measure.name}), mean (S.D.)", "", "Sample: all runs.", ""]
        lines.append("| | " + " | ".join(f"{lab} | paper" for lab in labels) + " |")
        lines.append("|---" * (1 + 2 * len(labels)) + "|")
        cells = []
        for lab in labels:
            a = methods[lab]["asymptotic"]
            cells += [_fmt(*a["mean_sd"]), _paper_cell(a["paper"], methods[lab]["paper_eta"] is not None)]
        windows = sorted({m["asymptotic_window"] for m in methods.values()})
        lines.append(f"| mean {measure.name} | " + " | ".join(cells) + " |")
        lines += _paper_footnote(dom)
        lines += ["", f"Window: {', '.join(windows)}.", "",
                  "### Tests on time to threshold, never-reaching runs counted as the budget", "",
                  f"Sample: the first table's (all runs, never-reaching ones at {budget}). One-way ANOVA across "
                  "methods; pairwise Student's t-tests with raw and Holm-Bonferroni adjusted p; beside them, "
                  "pairwise log-rank tests on all runs with the never-reaching ones right-censored at the last "
                  f"{unit}.",
                  ""]
        lines += _tests_rows(dom, "anova", "t_tests", logrank=True)
        untested = []
        for t in dom["tests"]:
            untested += _untested(f"{t['threshold']:g}", t["anova"], t["t_tests"])
            untested += _untested(f"{t['threshold']:g}", {}, t["logrank"], kind="log-rank")
        lines += _untested_block(untested, "Not tested")
        lines += ["", "### Tests on time to threshold over the runs that reached it", "",
                  "Sample: the second table's (only the runs that reached the threshold). One-way ANOVA and pairwise "
                  "Student's t-tests as above.", ""]
        lines += _tests_rows(dom, "anova_reached", "t_tests_reached", logrank=False)
        untested = []
        for t in dom["tests"]:
            untested += _untested(f"{t['threshold']:g}", t["anova_reached"], t["t_tests_reached"])
        lines += _untested_block(untested, "Not tested")
        at = dom["asymptotic_tests"]
        an = at["anova"]
        f_stat = "-" if an["F"] is None else f"{an['F']:.3g}"
        lines += ["", f"Asymptotic performance (all runs): ANOVA F = {f_stat}, p = {_p(an['p'])}."]
        lines += _untested_block(_untested("asymptotic", an, at["t_tests"]), "Not tested")
        lines += render_sections(dom)
        lines.append("")
    return "\n".join(lines)


def write_tables(report: dict, out: Path) -> None:
    write_section_tables(report, out)
    with (out / "time_to_threshold.csv").open("w", newline="") as f:
        w = csv.writer(f)
        # mean/sd: the runs that reached the threshold; mean_capped/sd_capped: never-reaching runs
        # counted as the budget (the paper's convention, its paper_mean/paper_sd; paper_eta where
        # the paper's number is at another eta than ours)
        w.writerow(["domain", "method", "eta", "threshold", "mean", "sd", "never_reached", "runs", "paper_mean",
                    "paper_sd", "mean_capped", "sd_capped", "budget", "paper_eta"])
        for env, dom in report["domains"].items():
            for lab, m in dom["methods"].items():
                for thr, t in m["ttt"].items():
                    p = t["paper"] or (None, None)
                    w.writerow([env, lab, m["eta"], thr, *t["mean_sd"], t["never"], m["runs"], *p, *t["capped"],
                                m["horizon"], m["paper_eta"]])
    with (out / "asymptotic.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["domain", "method", "eta", "window", "mean", "sd", "runs", "paper_mean", "paper_sd", "paper_eta"])
        for env, dom in report["domains"].items():
            for lab, m in dom["methods"].items():
                p = m["asymptotic"]["paper"] or (None, None)
                w.writerow([env, lab, m["eta"], m["asymptotic_window"], *m["asymptotic"]["mean_sd"], m["runs"], *p,
                            m["paper_eta"]])
    with (out / "tests.csv").open("w", newline="") as f:
        w = csv.writer(f)
        # *_capped: never-reaching runs counted as the budget; *_reached: only the runs that reached
        # the threshold; logrank_p: all runs, never-reaching ones censored; note: why a test is missing
        w.writerow(["domain", "threshold", "a", "b", "t_capped", "p_capped", "p_holm_capped", "anova_F_capped",
                    "anova_p_capped", "t_reached", "p_reached", "p_holm_reached", "anova_F_reached",
                    "anova_p_reached", "logrank_p", "note"])
        for env, dom in report["domains"].items():
            for t in dom["tests"]:
                an, anr = t["anova"], t["anova_reached"]
                for tt, tr, lr in zip(t["t_tests"], t["t_tests_reached"], t["logrank"]):
                    notes = [f"{k}: {r['note']}" for k, r in (("capped", tt), ("reached", tr), ("log-rank", lr))
                             if r.get("note")]
                    w.writerow([env, t["threshold"], tt["a"], tt["b"], tt["t"], tt["p"], tt.get("p_adjusted"),
                                an["F"], an["p"], tr["t"], tr["p"], tr.get("p_adjusted"), anr["F"], anr["p"],
                                lr["p"], "; ".join(notes)])


def _save_panels(plt, fig, axes, ylabel: str, path: Path) -> Path:
    """One row of per-threshold panels: y label on the first, legend on the last, saved."""
    axes = np.atleast_1d(axes)
    axes[0].set_ylabel(ylabel)
    axes[-1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_figures(report: dict, jobs: list[Job], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for env, dom in report["domains"].items():
        measure = MEASURES[dom["measure"]]
        unit, cmp = measure.unit, "<=" if measure.lower_is_better else ">="
        fig, ax = plt.subplots(figsize=(7, 4))
        for lab, m in dom["methods"].items():
            x = np.arange(1, m["horizon"] + 1)
            ax.plot(x, m["curve_mean"], label=lab, lw=1)
            ax.fill_between(x, m["curve_mean"] - m["curve_sem"], m["curve_mean"] + m["curve_sem"], alpha=0.25)
        ax.set(xlabel=unit, ylabel=f"{measure.name} (mean ± s.e. over runs)", title=f"{env}: learning curves",
               yscale=measure.yscale)
        ax.legend()
        fig.tight_layout()
        written.append(out / f"learning_curves_{env}.png")
        fig.savefig(written[-1], dpi=120)
        plt.close(fig)

        fig, axes = plt.subplots(1, len(dom["thresholds"]), figsize=(3.2 * len(dom["thresholds"]), 3), sharey=True)
        for i, (axk, thr) in enumerate(zip(np.atleast_1d(axes), dom["thresholds"])):
            for lab, m in dom["methods"].items():
                t, s = kaplan_meier(m["ttt_raw"][:, i], horizon=m["horizon"])
                axk.step(np.concatenate([[0], t]), np.concatenate([[1.0], s]), where="post", label=lab)
            axk.set(title=f"{cmp} {thr:g}", xlabel=unit, xscale="symlog")
        written.append(_save_panels(plt, fig, axes, "P(not yet reached)", out / f"kaplan_meier_{env}.png"))

        by_method: dict[str, list] = {}
        for lab, m in dom["methods"].items():
            by_method.setdefault(m["method"], []).append(m)
        if any(len({m["eta"] for m in ms}) > 1 for ms in by_method.values()):
            fig, axes = plt.subplots(1, len(dom["thresholds"]), figsize=(3.2 * len(dom["thresholds"]), 3.2))
            for i, (axk, thr) in enumerate(zip(np.atleast_1d(axes), dom["thresholds"])):
                for method, ms in by_method.items():
                    ms = sorted(ms, key=lambda m: m["eta"])
                    # the tables' convention: a never-reaching run counts as the budget
                    means = [m["ttt"][f"{thr:g}"]["capped"][0] for m in ms]
                    axk.plot([m["eta"] for m in ms], means, "o-", label=method)
                axk.set(xscale="log", xlabel="eta", title=f"{cmp} {thr:g}")
            written.append(_save_panels(plt, fig, axes, f"{unit}s to threshold\n(never reached = budget)",
                                        out / f"eta_grid_{env}.png"))

        profile = profile_figure(plt, env, dom, out)
        if profile is not None:
            written.append(profile)

    fr = [j for j in jobs if j.env == "fourrooms" and (j.path / "subgoals.csv").is_file()]
    if fr:
        from srs_torchrl.envs import FOURROOMS_LAYOUT, parse_layout

        kinds: dict[str, np.ndarray] = {}
        for j in fr:
            cells, _, grid = parse_layout(FOURROOMS_LAYOUT)
            counts = kinds.setdefault(j.method, np.zeros(grid.shape))
            seen = set()
            with (j.path / "subgoals.csv").open() as f:
                for r in csv.DictReader(f):
                    key = (r["series"], r["order"])
                    if key in seen:
                        continue
                    seen.add(key)
                    rr, cc = cells[int(float(r["state"]))].tolist()
                    counts[rr, cc] += 1
        fig, axes = plt.subplots(1, len(kinds), figsize=(3.2 * len(kinds), 3.2))
        for axk, (method, counts) in zip(np.atleast_1d(axes), kinds.items()):
            _, _, grid = parse_layout(FOURROOMS_LAYOUT)
            img = np.where(grid.numpy() < 0, np.nan, counts)
            cmap = plt.get_cmap("viridis").copy()
            cmap.set_bad("0.15")  # walls
            im = axk.imshow(img, cmap=cmap)
            axk.set(title=f"{PAPER_METHOD_NAMES['fourrooms'].get(method, method)} subgoals", xticks=[], yticks=[])
            fig.colorbar(im, ax=axk, fraction=0.046)
        fig.tight_layout()
        written.append(out / "subgoals_fourrooms.png")
        fig.savefig(written[-1], dpi=120)
        plt.close(fig)
    return written


def _jsonable(report: dict) -> dict:
    def conv(x):
        if isinstance(x, dict):
            return {k: conv(v) for k, v in x.items() if not k.endswith("_raw")}
        if isinstance(x, (list, tuple)):
            return [conv(v) for v in x]
        if isinstance(x, np.ndarray):
            return x.tolist()
        if isinstance(x, float) and math.isnan(x):
            return None
        return x

    return conv(report)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m srs_torchrl.report", description=__doc__.split("\n")[0])
    p.add_argument("dirs", nargs="+", help="job or multirun directories")
    p.add_argument("--out", help="where to write the report (default: <first dir>/report)")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--convention", choices=["ours", "authors"],
                   help="score every job by this rule (default: each job's env.metrics.convention); the other "
                        "convention is reported beside it")
    args = p.parse_args(argv)
    try:
        jobs = find_jobs(args.dirs)
        report = build_report(jobs, args.convention)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else Path(args.dirs[0]) / "report"
    out.mkdir(parents=True, exist_ok=True)
    md = render_markdown(report)
    (out / "report.md").write_text(md)
    (out / "report.json").write_text(json.dumps(_jsonable(report), indent=1))
    write_tables(report, out)
    if not args.no_figures:
        write_figures(report, jobs, out)
    print(md)
    print(f"\nwritten to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
