"""Test success against training env steps: our Fetch jobs beside the SB3 peer's runs, in one figure.

    python benchmarks/peer_curves.py --ours JOB [JOB ...] --sb3 DIR [DIR ...] --out curves.png [--title T] [--mean] [--stats]

``JOB``: a job folder of ``python -m srs_torchrl.train`` (its ``epochs.csv``, or ``epochs.csv.partial``
of a job stopped by its time limit: one line per run and epoch, the ``env_steps`` column is a run's
training env steps); ``DIR``: an output folder of
``benchmarks/sb3_her_fetch.py`` (``sb3_epochs.csv``). Also writes the points as ``<out>.csv``
(source, seed, run, epoch, train_env_steps, test_success_rate).
"""
from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np


def our_curves(job: Path) -> list[dict]:
    import yaml

    seed = yaml.safe_load((job / "config.yaml").read_text()).get("seed")
    path = job / "epochs.csv"
    if not path.is_file():  # a job stopped by its time limit (SIGINT/SIGTERM) leaves its epochs so far
        path = job / "epochs.csv.partial"
    rows = list(csv.DictReader(path.open()))
    return [{"source": "srs_torchrl", "seed": seed, "run": int(r["run"]), "epoch": int(r["epoch"]),
             "train_env_steps": int(float(r["env_steps"])), "test_success_rate": float(r["test_success_rate"])}
            for r in rows]


def sb3_curves(out: Path) -> list[dict]:
    config = json.loads((out / "sb3_config.json").read_text())
    seed, tau = config["seed"], float(config.get("tau", 0.05))
    source = "sb3" if tau == 0.05 else f"sb3 tau {tau:g}"  # a variant of the peer is its own line
    return [{"source": source, "seed": int(seed), "run": 0, "epoch": int(r["epoch"]),
             "train_env_steps": int(r["train_env_steps"]), "test_success_rate": float(r["test_success_rate"])}
            for r in csv.DictReader((out / "sb3_epochs.csv").open())]


def print_stats(points: list[dict]) -> None:
    """Per source and epoch: mean (S.D.) of the runs' test success rates, and Welch's t-test p of each
    other source against ``srs_torchrl`` at that epoch (runs with every epoch only)."""
    from scipy import stats

    runs = {}
    for pt in points:
        runs.setdefault((pt["source"], pt["seed"], pt["run"]), {})[pt["epoch"]] = pt["test_success_rate"]
    epochs = sorted({pt["epoch"] for pt in points})
    table = {}
    for (source, _, _), rates in runs.items():
        if all(e in rates for e in epochs):
            table.setdefault(source, []).append([rates[e] for e in epochs])
    ours = np.array(table.get("srs_torchrl", []))
    for source, rows in sorted(table.items()):
        m = np.array(rows)
        cells = [f"{m[:, i].mean():.2f} ({m[:, i].std(ddof=1) if len(m) > 1 else 0:.2f})" for i in range(len(epochs))]
        print(f"{source} ({len(m)} runs): " + " | ".join(cells))
        if source != "srs_torchrl" and len(ours) > 1 and len(m) > 1:
            ps = [stats.ttest_ind(ours[:, i], m[:, i], equal_var=False).pvalue for i in range(len(epochs))]
            print(f"  p, srs_torchrl vs {source}: " + " | ".join(f"{p:.3g}" for p in ps))


def main(argv=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--ours", nargs="*", type=Path, default=[])
    p.add_argument("--sb3", nargs="*", type=Path, default=[])
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--title", default="FetchPush-v4, DDPG + HER")
    p.add_argument("--mean", action="store_true", help="one line per source (mean over runs, S.D. band)")
    p.add_argument("--stats", action="store_true",
                   help="print per source and epoch the mean (S.D.) test success and Welch's p against srs_torchrl")
    args = p.parse_args(argv)
    points = [pt for j in args.ours for pt in our_curves(j)] + [pt for d in args.sb3 for pt in sb3_curves(d)]
    if not points:
        raise SystemExit("nothing to draw: give --ours and/or --sb3 folders")
    fig, ax = plt.subplots(figsize=(6.5, 4))
    lines = {}
    for pt in points:
        lines.setdefault((pt["source"], pt["seed"], pt["run"]), []).append(pt)
    if args.mean:  # one line per source: the mean over its runs, +- one S.D. shaded
        for source in sorted({k[0] for k in lines}):
            by_step = {}
            for key, pts in lines.items():
                for q in pts if key[0] == source else []:
                    by_step.setdefault(q["train_env_steps"], []).append(q["test_success_rate"])
            steps = sorted(by_step)
            mean = np.array([np.mean(by_step[x]) for x in steps])
            sd = np.array([np.std(by_step[x], ddof=1) if len(by_step[x]) > 1 else 0.0 for x in steps])
            n = sum(1 for k in lines if k[0] == source)
            (line,) = ax.plot(steps, mean, "-" if source == "srs_torchrl" else "--", marker="o", markersize=3,
                              label=f"{source} (mean of {n} runs, +- S.D.)")
            ax.fill_between(steps, mean - sd, mean + sd, color=line.get_color(), alpha=0.15)
    for (source, seed, run), pts in sorted(lines.items(), key=lambda kv: str(kv[0])) if not args.mean else []:
        pts.sort(key=lambda q: q["train_env_steps"])
        ax.plot([q["train_env_steps"] for q in pts], [q["test_success_rate"] for q in pts],
                "-" if source == "srs_torchrl" else "--", marker="o", markersize=3,
                label=f"{source} seed {seed}" + (f" run {run}" if run else ""))
    ax.set_xlabel("training env steps per run")
    ax.set_ylabel("test success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(args.title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    if args.stats:
        print_stats(points)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    with args.out.with_suffix(".csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(points[0]))
        w.writeheader()
        w.writerows(points)


if __name__ == "__main__":
    main()
