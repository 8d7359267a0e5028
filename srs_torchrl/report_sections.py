"""The report's second-pass sections: other scoring conventions, series-level tests, robust
aggregates, and subgoal series that cannot be achieved.

:func:`add_sections` fills a domain of :func:`srs_torchrl.report.build_report` (it reads the
per-condition raw arrays the report keeps: ``ttt_raw``, ``asym_raw``, ``curve_raw``, ``goal_raw``,
``series_raw``); :func:`render_sections` writes their markdown, :func:`write_section_tables` their
CSV files and :func:`profile_figure` the performance-profile figure.

Example (``python -m srs_torchrl.report DIR`` calls these; a domain of a report is a dict):
    >>> dom = {"measure": "epochs"}
    >>> render_sections(dom)
    []
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

__all__ = ["add_sections", "render_sections", "write_section_tables", "profile_figure"]

BOOT_REPS = 2000  # bootstrap resamples for the IQM intervals (seeded: the report is reproducible)


def _capped(ttt: np.ndarray, horizon: int) -> np.ndarray:
    return np.where(np.isnan(ttt), float(horizon), ttt)


def _mean_sd(x) -> tuple[float, float]:
    x = np.asarray(x, float)
    return float(x.mean()), float(x.std(ddof=1)) if x.size > 1 else math.nan


def _conventions(dom: dict, others: dict) -> dict:
    import torch

    out = {}
    for name, rule in others.items():
        methods = {}
        for label, m in dom["methods"].items():
            curve, goal = torch.from_numpy(m["curve_raw"]), torch.from_numpy(m["goal_raw"])
            ttt = rule.time_to_threshold(curve, goal, dom["thresholds"]).numpy()
            asym = rule.asymptotic(curve).numpy()
            methods[label] = {
                "ttt": {f"{thr:g}": {"capped": _mean_sd(_capped(ttt[:, i], m["horizon"])),
                                     "never": int(np.isnan(ttt[:, i]).sum()),
                                     "headline": m["ttt"][f"{thr:g}"]["capped"],
                                     "paper": m["ttt"][f"{thr:g}"]["paper"]}
                        for i, thr in enumerate(dom["thresholds"])},
                "asymptotic": {"mean_sd": _mean_sd(asym), "headline": m["asymptotic"]["mean_sd"],
                               "paper": m["asymptotic"]["paper"], "window": rule.window_label(m["horizon"])},
            }
        out[name] = {"rule": rule.describe(next(iter(dom["methods"].values()))["horizon"]), "methods": methods}
    return out


def _series_tests(dom: dict) -> list[dict]:
    from srs_torchrl.metrics.nested import series_level_tests

    out = []
    for i, thr in enumerate(dom["thresholds"]):
        groups = {lab: (_capped(m["ttt_raw"][:, i], m["horizon"]), m["series_raw"]) for lab, m in dom["methods"].items()}
        rows = series_level_tests(groups)
        run_level = {(t["a"], t["b"]): t for t in dom["tests"][i]["t_tests"]}
        for r in rows:
            t = run_level.get((r["a"], r["b"]), {})
            r["p_run_holm"] = t.get("p_adjusted")
            run_sig = r["p_run_holm"] is not None and r["p_run_holm"] < 0.05
            made = [r[k] for k in ("p_welch_holm", "p_mixed_holm") if r.get(k) is not None]
            # None: nothing to survive (not significant over runs), or no series-level test could be made
            r["survives"] = None if not run_sig or not made else all(p < 0.05 for p in made)
        out.append({"threshold": thr, "rows": rows})
    groups = {lab: (m["asym_raw"], m["series_raw"]) for lab, m in dom["methods"].items()}
    out.append({"threshold": "asymptotic", "rows": series_level_tests(groups)})
    return out


def _robust(dom: dict) -> dict:
    from srs_torchrl.metrics.robust import bootstrap_ci, iqm

    out = {}
    for lab, m in dom["methods"].items():
        strata = m["series_raw"]
        cells = {}
        for i, thr in enumerate(dom["thresholds"]):
            v = _capped(m["ttt_raw"][:, i], m["horizon"])
            cells[f"{thr:g}"] = {"iqm": float(iqm(v)), "ci_runs": bootstrap_ci(v, strata, reps=BOOT_REPS),
                                 "ci_series": bootstrap_ci(v, strata, reps=BOOT_REPS, nested=True)}
        v = m["asym_raw"]
        cells["asymptotic"] = {"iqm": float(iqm(v)), "ci_runs": bootstrap_ci(v, strata, reps=BOOT_REPS),
                               "ci_series": bootstrap_ci(v, strata, reps=BOOT_REPS, nested=True)}
        out[lab] = cells
    return out


def _read_rows(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _feasibility(dom: dict, groups: dict) -> dict:
    """Per condition: the flagged subgoals of its jobs' ``subgoals.csv``, and the tables re-scored
    without the series that hold a centre in an obstacle or a wall."""
    from srs_torchrl.shaping.feasibility import flags_from_rows, unachievable_series

    out = {}
    for lab, js in groups.items():
        files = [j.path / "subgoals.csv" for j in js if (j.path / "subgoals.csv").is_file()]
        if not files:
            continue
        flags = []
        for j, f in zip(js, files):
            flags += flags_from_rows(j.cfg["env"], _read_rows(f))
        flags = sorted(set(flags), key=lambda f: (f.series, f.order))
        m = dom["methods"][lab]
        entry = {"flags": [f.text() for f in flags], "excluded": unachievable_series(flags), "rescored": None}
        if entry["excluded"]:
            keep = ~np.isin(m["series_raw"], entry["excluded"])
            entry["runs_kept"] = int(keep.sum())
            entry["rescored"] = {f"{thr:g}": {"all": m["ttt"][f"{thr:g}"]["capped"],
                                              "kept": _mean_sd(_capped(m["ttt_raw"][keep, i], m["horizon"]))}
                                 for i, thr in enumerate(dom["thresholds"])}
            entry["rescored"]["asymptotic"] = {"all": m["asymptotic"]["mean_sd"], "kept": _mean_sd(m["asym_raw"][keep])}
        out[lab] = entry
    return out


def add_sections(dom: dict, env: str, groups: dict, others: dict) -> None:
    """Fill ``dom`` (an episode domain of the report) with the four sections."""
    if dom["measure"] != "steps":
        return
    dom["conventions"] = _conventions(dom, others)
    dom["series_tests"] = _series_tests(dom)
    dom["robust"] = _robust(dom)
    dom["feasibility"] = _feasibility(dom, groups)


def _f(pair, digits=2) -> str:
    if not pair or pair[0] is None or (isinstance(pair[0], float) and math.isnan(pair[0])):
        return "-"
    m, sd = pair
    return f"{m:.{digits}f}" + ("" if sd is None or math.isnan(sd) else f" ({sd:.{digits}f})")


def _p(x) -> str:
    return "-" if x is None else (f"{x:.3g}" if x >= 1e-4 else f"{x:.1e}")


def render_sections(dom: dict) -> list[str]:
    """Markdown of the sections (nothing for a domain without them)."""
    if "conventions" not in dom:
        return []
    lines = []
    labels = list(dom["methods"])
    for name, c in dom["conventions"].items():
        title = {"authors": "the authors' convention", "ours": "our convention"}.get(name, f"convention {name}")
        lines += ["", f"### Scored under {title}", "",
                  f"Rule: {c['rule']}. The tables above: {dom['rule']}. Each cell: this rule's mean (S.D.), "
                  "never-reaching runs counted as the budget [how many], then the change from the tables above, "
                  "then the paper's.", "",
                  "| Thres. | " + " | ".join(f"{lab} | change | paper" for lab in labels) + " |",
                  "|---" * (1 + 3 * len(labels)) + "|"]
        for thr in dom["thresholds"]:
            cells = []
            for lab in labels:
                t = c["methods"][lab]["ttt"][f"{thr:g}"]
                never = f" [{t['never']}]" if t["never"] else ""
                cells += [_f(t["capped"]) + never, f"{t['capped'][0] - t['headline'][0]:+.2f}", _f(t["paper"], 1)]
            lines.append(f"| {thr:g} | " + " | ".join(cells) + " |")
        cells = []
        for lab in labels:
            a = c["methods"][lab]["asymptotic"]
            cells += [_f(a["mean_sd"]), f"{a['mean_sd'][0] - a['headline'][0]:+.2f}", _f(a["paper"], 1)]
        window = next(iter(c["methods"].values()))["asymptotic"]["window"]
        lines.append(f"| asymptotic ({window}) | " + " | ".join(cells) + " |")
    lines += ["", "### Series-level tests (runs nested in subgoal series)", "",
              "Sample: the first table's capped times, and the asymptotes. A unit is a subgoal series for a shaped "
              "method, a run for the base learner. Welch: Welch's t-test on the unit means. Mixed: "
              "`value ~ method + (1 | unit)` (statsmodels MixedLM, REML), the method effect's Wald p. Holm over each "
              "row group. Run-level: the Student's t-test's Holm p of the tests above. Survives: significant "
              "(p < 0.05) at run level and under each series-level test that could be made (a mixed model that "
              "did not fit shows `-`); `no`: significant at run level only.",
              "", "| Thres. | pair | units | Welch p (Holm) | mixed effect | mixed p (Holm) | run-level p (Holm) | "
              "survives |", "|---|---|---|---|---|---|---|---|"]
    for block in dom["series_tests"]:
        for r in block["rows"]:
            survives = {None: "-", True: "yes", False: "**no**"}[r.get("survives")]
            eff = "-" if r["effect"] is None else f"{r['effect']:+.2f}"
            lines.append(f"| {block['threshold'] if block['threshold'] == 'asymptotic' else format(block['threshold'], 'g')}"
                         f" | {r['a']} vs {r['b']} | {r['units_a']} / {r['units_b']} | {_p(r['p_welch'])} "
                         f"({_p(r.get('p_welch_holm'))}) | {eff} | {_p(r['p_mixed'])} ({_p(r.get('p_mixed_holm'))}) | "
                         f"{_p(r.get('p_run_holm'))} | {survives} |")
    notes = sorted({f"{r['a']} vs {r['b']}: {r['note']}" for b in dom["series_tests"] for r in b["rows"] if r["note"]})
    if notes:
        lines += ["", "Notes: " + "; ".join(notes) + "."]
    lines += ["", "### Robust aggregates: interquartile mean, 95% stratified bootstrap intervals", "",
              f"IQM of the capped times (and of the asymptotes). Intervals: percentile, {BOOT_REPS} resamples, seed 0; "
              "`runs`: runs resampled within each series (rliable's stratified bootstrap, series held fixed); "
              "`series`: series resampled, then runs within them (carries the between-series spread). "
              "`srs_torchrl.metrics.robust`.", "",
              "| Thres. | " + " | ".join(f"{lab} IQM | runs CI | series CI" for lab in labels) + " |",
              "|---" * (1 + 3 * len(labels)) + "|"]
    for key in [f"{t:g}" for t in dom["thresholds"]] + ["asymptotic"]:
        cells = []
        for lab in labels:
            r = dom["robust"][lab][key]
            cells += [f"{r['iqm']:.2f}", "[{:.2f}, {:.2f}]".format(*r["ci_runs"]),
                      "[{:.2f}, {:.2f}]".format(*r["ci_series"])]
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    feas = dom["feasibility"]
    lines += ["", "### Subgoal series that cannot be achieved", ""]
    if not feas:
        lines.append("No job directory holds a `subgoals.csv`: not checked.")
    for lab, e in feas.items():
        if not e["flags"]:
            lines.append(f"- {lab}: every subgoal of every series lies in free space and can be reached.")
            continue
        lines.append(f"- {lab}: " + "; ".join(e["flags"]) + ".")
        if e["rescored"]:
            cells = ", ".join(f"{k}: {_f(v['all'])} -> {_f(v['kept'])}" for k, v in e["rescored"].items())
            lines.append(f"  Without series {', '.join(map(str, e['excluded']))} ({e['runs_kept']} runs kept), "
                         f"capped mean (S.D.): {cells}.")
    return lines


def write_section_tables(report: dict, out: Path) -> None:
    """``conventions.csv``, ``series_tests.csv``, ``robust.csv`` for the domains that have them."""
    doms = {env: d for env, d in report["domains"].items() if "conventions" in d}
    if not doms:
        return
    with (out / "conventions.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["domain", "method", "convention", "threshold", "mean_capped", "sd_capped", "never_reached",
                    "headline_mean", "paper_mean", "paper_sd"])
        for env, dom in doms.items():
            for name, c in dom["conventions"].items():
                for lab, m in c["methods"].items():
                    for thr, t in m["ttt"].items():
                        p = t["paper"] or (None, None)
                        w.writerow([env, lab, name, thr, *t["capped"], t["never"], t["headline"][0], *p])
                    a = m["asymptotic"]
                    p = a["paper"] or (None, None)
                    w.writerow([env, lab, name, "asymptotic", *a["mean_sd"], 0, a["headline"][0], *p])
    with (out / "series_tests.csv").open("w", newline="") as f:
        w = csv.writer(f)
        cols = ["units_a", "units_b", "t_welch", "p_welch", "p_welch_holm", "effect", "p_mixed", "p_mixed_holm",
                "p_run_holm", "survives", "note"]
        w.writerow(["domain", "threshold", "a", "b", *cols])
        for env, dom in doms.items():
            for block in dom["series_tests"]:
                thr = block["threshold"] if isinstance(block["threshold"], str) else f"{block['threshold']:g}"
                for r in block["rows"]:
                    w.writerow([env, thr, r["a"], r["b"], *[r.get(k) for k in cols]])
    with (out / "robust.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["domain", "method", "threshold", "iqm", "ci_runs_low", "ci_runs_high", "ci_series_low",
                    "ci_series_high"])
        for env, dom in doms.items():
            for lab, cells in dom["robust"].items():
                for key, r in cells.items():
                    w.writerow([env, lab, key, r["iqm"], *r["ci_runs"], *r["ci_series"]])


def profile_figure(plt, env: str, dom: dict, out: Path) -> Path | None:
    """Performance profiles: the fraction of runs whose capped time (per threshold) or asymptote is
    at most tau, with 95% stratified-bootstrap bands."""
    if "robust" not in dom:
        return None
    from srs_torchrl.metrics.robust import performance_profile, profile_band

    keys = [f"{t:g}" for t in dom["thresholds"]] + ["asymptotic"]
    fig, axes = plt.subplots(1, len(keys), figsize=(3.2 * len(keys), 3.2))
    for i, (ax, key) in enumerate(zip(np.atleast_1d(axes), keys)):
        for lab, m in dom["methods"].items():
            v = m["asym_raw"] if key == "asymptotic" else _capped(m["ttt_raw"][:, i], m["horizon"])
            taus = np.unique(np.quantile(np.concatenate([mm["asym_raw"] if key == "asymptotic" else
                                                         _capped(mm["ttt_raw"][:, i], mm["horizon"])
                                                         for mm in dom["methods"].values()]), np.linspace(0, 1, 60)))
            lo, hi = profile_band(v, m["series_raw"], taus, reps=300)
            ax.step(taus, performance_profile(v, taus), where="post", label=lab)
            ax.fill_between(taus, lo, hi, step="post", alpha=0.2)
        lo_x, hi_x = ax.get_xlim()
        wide = lo_x > 0 and hi_x / lo_x > 20  # a log axis only where the values span decades
        ax.set(title="asymptote (steps)" if key == "asymptotic" else f"time to <= {key}",
               xlabel="steps" if key == "asymptotic" else "episodes (never = budget)",
               xscale="log" if wide else "linear")
    np.atleast_1d(axes)[0].set_ylabel("fraction of runs <= tau")
    np.atleast_1d(axes)[-1].legend(fontsize=7)
    fig.tight_layout()
    path = out / f"performance_profile_{env}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
