"""Outputs unchanged: a fixed list of tiny training jobs, their outputs, and a byte-for-byte comparison.

    # at the commit before a change (a second worktree), then at the change:
    (cd /work/redesign_base && python /work/redesign/benchmarks/outputs_identical.py run --tree . --out /tmp/ref)
    (cd /work/redesign && python benchmarks/outputs_identical.py run --tree . --out /tmp/new)
    python benchmarks/outputs_identical.py compare /tmp/ref /tmp/new

``run`` trains every configuration of :data:`JOBS` with the package found in ``--tree`` (one
process; each job through ``srs_torchrl.training.runner.run_job``, the function behind
``python -m srs_torchrl.train``) and writes, per job, its ``episodes.csv`` or ``epochs.csv``, its
``subgoals.csv``/``subgoals.json`` and ``params.npz``: every tensor of the learner's loss module
(``state_dict``: the Q table, the actor's and critic's weights, DDPG's networks and targets) at
the end of the job. ``compare`` compares two such trees file by file, byte for byte (``.npz``:
key names, dtypes, shapes and raw bytes of every array) and prints one line per job.

The list covers both episode domains, every shaping (none, HSRS, RSRS, NRS in both variants, a
learned potential), the numba and torch kernels of the fused engines and the Collector engine,
slip on and off, partial orders, a subgoal at the start state, the terminal-potential settings,
and pick-and-place with and without hindsight replay, each at a budget of seconds.

Partial orders and a subgoal at the start are not config values: the job's subgoal file is read
as usual, then turned into a partial order (subgoal 0 and 1 roots, 2 requiring both) by patching
``read_subgoal_csv`` wherever the package imported it (found by identity, so the patch does not
depend on the package's layout). The final parameters come from the experiment the job built:
``build_experiment`` is wrapped wherever the runner reaches it.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import sys
import tempfile
import time
from pathlib import Path

FR = ["env=fourrooms", "runs=3", "episodes=12", "env.max_steps=300", "agent.lr=0.25", "shaping.eta=0.1"]
PB = ["env=pinball", "runs=2", "episodes=3", "env.max_steps=400", "agent.lr=0.001", "agent.normalize_step=true",
      "shaping.eta=1000"]
PP = ["env=pickplace", "runs=2", "epochs=1", "env.workers=2", "env.parallel=false", "agent.cycles=2",
      "agent.rollouts_per_cycle=1", "agent.batches=2", "agent.test_rollouts=1", "agent.buffer_size=1000",
      "agent.batch_size=32", "agent.hidden=16", "env.range_episodes=2"]

#: name -> (overrides, subgoal patch: None | "partial" | "start")
JOBS: dict[str, tuple[list[str], str | None]] = {
    "fr_hsrs_numba_slip": (FR + ["shaping=hsrs", "kernel=numba"], None),
    "fr_hsrs_torch_slip": (FR + ["shaping=hsrs", "kernel=torch"], None),
    "fr_hsrs_numba_noslip": (FR + ["shaping=hsrs", "kernel=numba", "env.slip=0"], None),
    "fr_rsrs_numba_noslip": (FR + ["shaping=rsrs", "kernel=numba", "env.slip=0", "shaping.subgoals=generate"], None),
    "fr_rsrs_torch_slip": (FR + ["shaping=rsrs", "kernel=torch"], None),
    "fr_nrs_numba": (FR + ["shaping=nrs", "kernel=numba", "shaping.eta=0.01"], None),
    "fr_nrs_authors_torch": (FR + ["shaping=nrs", "kernel=torch", "shaping.variant=authors"], None),
    "fr_none_numba": (FR + ["shaping=none", "kernel=numba"], None),
    "fr_none_torch_expected": (FR + ["shaping=none", "kernel=torch", "agent.target=expected"], None),
    "fr_hsrs_numba_expected_authors": (FR + ["shaping=hsrs", "kernel=numba", "agent.target=expected",
                                             "shaping.terminal_potential=authors"], None),
    "fr_hsrs_collector": (FR + ["shaping=hsrs", "engine=collector", "runs=1", "episodes=3"], None),
    "fr_learned_collector": (FR + ["shaping=hsrs", "shaping.potential=learned", "runs=1", "episodes=3"], None),
    "fr_partial_numba": (FR + ["shaping=hsrs", "kernel=numba"], "partial"),
    "fr_partial_torch": (FR + ["shaping=hsrs", "kernel=torch", "env.slip=0"], "partial"),
    "fr_start_numba": (FR + ["shaping=hsrs", "kernel=numba"], "start"),
    "fr_start_torch_nrs": (FR + ["shaping=nrs", "kernel=torch"], "start"),
    "pb_hsrs_numba": (PB + ["shaping=hsrs", "kernel=numba"], None),
    "pb_hsrs_torch": (PB + ["shaping=hsrs", "kernel=torch"], None),
    "pb_rsrs_numba_goalonly": (PB + ["shaping=rsrs", "kernel=numba", "env.reward_mode=goal_only"], None),
    "pb_nrs_numba_nonoise": (PB + ["shaping=nrs", "kernel=numba", "env.noise=0", "shaping.eta=100"], None),
    "pb_nrs_authors_torch": (PB + ["shaping=nrs", "kernel=torch", "shaping.variant=authors", "shaping.eta=100"],
                             None),
    "pb_none_numba_advantage": (PB + ["shaping=none", "kernel=numba", "agent.variant=advantage"], None),
    "pb_none_torch": (PB + ["shaping=none", "kernel=torch", "agent.normalize_step=false", "agent.lr=0.0001"], None),
    "pb_hsrs_collector": (PB + ["shaping=hsrs", "engine=collector", "runs=1", "episodes=1", "env.max_steps=150"],
                          None),
    "pb_partial_numba": (PB + ["shaping=hsrs", "kernel=numba"], "partial"),
    "pb_partial_torch": (PB + ["shaping=hsrs", "kernel=torch"], "partial"),
    "pb_start_numba": (PB + ["shaping=hsrs", "kernel=numba", "shaping.terminal_potential=authors"], "start"),
    "pp_single_noher": (PP + ["env.goal=single", "agent.her=none", "shaping=hsrs"], None),
    "pp_multi_her": (PP + ["shaping=hsrs"], None),
    "pp_multi_her_nrs": (PP + ["shaping=nrs"], None),
}


def _patch_subgoals(kind: str | None):
    """Replaces ``read_subgoal_csv`` (wherever imported) by one that reshapes what it read."""
    from srs_torchrl.shaping import sources
    from srs_torchrl.shaping.series import SubgoalSeries

    original = sources.read_subgoal_csv
    if kind is None:
        return contextlib.nullcontext()

    def patched(path, columns, extra=()):
        series, extras = original(path, columns, extra)
        first = series.centres[0]  # [K, d] of the first series
        if kind == "partial":  # three subgoals: the first series' two, then a third; 2 requires 0 and 1
            third = series.centres[1, 0] if series.num_series > 1 else first[-1]
            cs = [first[0].tolist(), first[1].tolist(), third.tolist()]
            out = SubgoalSeries.partial_order(cs, edges=[(0, 2), (1, 2)], label=int(series.labels[0]))
        else:  # "start": the start state itself is the first subgoal, then the first series' subgoals
            start = [0.0] if len(columns) == 1 else [0.2, 0.9]
            cs = [start, *[c.tolist() for c in first[: int(series.lengths[0])]]]
            out = SubgoalSeries.ordered([cs], labels=[int(series.labels[0])])
        k = out.num_subgoals
        return out, {key: v[:1, :1].expand(1, k).clone() for key, v in extras.items()}

    @contextlib.contextmanager
    def ctx():
        hits = []
        for mod in list(sys.modules.values()):
            if mod is not None and getattr(mod, "__name__", "").startswith("srs_torchrl"):
                for name, value in list(vars(mod).items()):
                    if value is original:
                        hits.append((mod, name))
                        setattr(mod, name, patched)
        try:
            yield
        finally:
            for mod, name in hits:
                setattr(mod, name, original)

    return ctx()


@contextlib.contextmanager
def _capture_experiment(box: list):
    """Wraps every ``build_experiment`` the package's modules hold, to keep the built experiment."""
    import srs_torchrl.training.runner  # noqa: F401  (imports what the runner reaches)

    originals = {}
    for mod in list(sys.modules.values()):
        if mod is not None and getattr(mod, "__name__", "").startswith("srs_torchrl"):
            fn = vars(mod).get("build_experiment")
            if callable(fn):
                originals[(mod, "build_experiment")] = fn

    def wrap(fn):
        def wrapped(*a, **k):
            x = fn(*a, **k)
            box.append(x)
            return x
        return wrapped

    for (mod, name), fn in originals.items():
        setattr(mod, name, wrap(fn))
    try:
        yield
    finally:
        for (mod, name), fn in originals.items():
            setattr(mod, name, fn)


def run_one(name: str, overrides: list[str], patch: str | None, out: Path) -> float:
    import numpy as np
    import torch
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from srs_torchrl.config import register_configs
    from srs_torchrl.config_dir import CONF_DIR
    from srs_torchrl.training.runner import run_job

    register_configs()
    job = out / name
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[*overrides, "progress=false", "logger=none", f"output_dir={job}",
                                           "checkpoint_interval_s=1000000"])
    OmegaConf.resolve(cfg)
    box: list = []
    t0 = time.perf_counter()
    with _patch_subgoals(patch), _capture_experiment(box), contextlib.redirect_stdout(io.StringIO()):
        run_job(cfg)
    wall = time.perf_counter() - t0
    state = box[-1].loss.state_dict()
    arrays = {k: v.detach().cpu().contiguous().numpy() for k, v in state.items() if isinstance(v, torch.Tensor)}
    np.savez(job / "params.npz", **arrays)
    # Only what the comparison reads stays (config.yaml names the output directory).
    for p in job.iterdir():
        if p.is_dir():
            import shutil

            shutil.rmtree(p)
        elif p.name not in ("episodes.csv", "epochs.csv", "subgoals.csv", "subgoals.json", "params.npz"):
            p.unlink()
    return wall


def compare(a: Path, b: Path) -> int:
    import numpy as np

    bad = 0
    names = sorted({p.name for p in a.iterdir() if p.is_dir()} | {p.name for p in b.iterdir() if p.is_dir()})
    for name in names:
        da, db = a / name, b / name
        fa = sorted(p.name for p in da.iterdir()) if da.is_dir() else []
        fb = sorted(p.name for p in db.iterdir()) if db.is_dir() else []
        problems = []
        if fa != fb:
            problems.append(f"files {fa} vs {fb}")
        for f in sorted(set(fa) & set(fb)):
            if f.endswith(".npz"):
                xa, xb = np.load(da / f), np.load(db / f)
                if sorted(xa.files) != sorted(xb.files):
                    problems.append(f"{f}: keys {sorted(xa.files)} vs {sorted(xb.files)}")
                    continue
                for k in xa.files:
                    va, vb = xa[k], xb[k]
                    if va.dtype != vb.dtype or va.shape != vb.shape or va.tobytes() != vb.tobytes():
                        n = int((va != vb).sum()) if va.shape == vb.shape else -1
                        problems.append(f"{f}:{k} differs ({n} of {va.size} entries)")
            elif (da / f).read_bytes() != (db / f).read_bytes():
                problems.append(f"{f} differs")
        files = ", ".join(f for f in fa if f != "params.npz")
        print(f"{'identical' if not problems else 'DIFFERENT'}  {name:32s} {files} + params.npz"
              + ("" if not problems else "  <- " + "; ".join(problems)))
        bad += bool(problems)
    print(f"{len(names) - bad} of {len(names)} jobs byte-identical")
    return bad


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--tree", required=True, help="the checkout whose srs_torchrl runs the jobs")
    r.add_argument("--out", required=True)
    r.add_argument("--only", nargs="*", help="a subset of the job names")
    c = sub.add_parser("compare")
    c.add_argument("a")
    c.add_argument("b")
    args = p.parse_args()
    if args.cmd == "compare":
        return 1 if compare(Path(args.a), Path(args.b)) else 0
    tree = Path(args.tree).resolve()
    sys.path.insert(0, str(tree))
    os.chdir(tree)
    import warnings

    warnings.filterwarnings("ignore")
    import srs_torchrl

    if not Path(srs_torchrl.__file__).resolve().is_relative_to(tree):
        raise SystemExit(f"srs_torchrl imported from {srs_torchrl.__file__}, not from {tree}")
    import torch

    torch.set_num_threads(1)
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    for name, (overrides, patch) in JOBS.items():
        if args.only and name not in args.only:
            continue
        wall = run_one(name, overrides, patch, out)
        print(f"{name:32s} {wall:6.1f} s", flush=True)
    (out / "jobs.json").write_text(json.dumps({k: v[0] + ([f"<subgoals: {v[1]}>"] if v[1] else [])
                                               for k, v in JOBS.items()}, indent=1))
    print(f"all jobs: {time.perf_counter() - t0:.0f} s ({srs_torchrl.__file__})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
