"""Wall time of the README's test command (what CI runs), warm and fresh entry-point processes.

    python benchmarks/suite_time.py [--modes warm fresh] [--repeats 1]

Runs the README's test command from the repository root, once per mode and repeat, one after the
other: ``warm`` is the default (the CLI tests' processes are forked from a warm interpreter,
tests/entrypoints.py), ``fresh`` sets ``SRS_TESTS_FRESH_INTERPRETERS=1`` (every entry point test
starts a fresh ``python``, as the suite did before). Prints JSON: each run's wall time, pytest's
summary line and the load average before it. The command is read from README.md, so this
measures what a user and CI run.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from timing import run_header  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def readme_test_command() -> list[str]:
    m = re.search(r"&& (python -m pytest [^\n`]*)", (ROOT / "README.md").read_text())
    if not m:
        raise SystemExit("README.md has no `... && python -m pytest ...` command")
    return shlex.split(m.group(1))


def run_suite(mode: str) -> dict:
    env = dict(os.environ)
    env.pop("SRS_TESTS_FRESH_INTERPRETERS", None)
    if mode == "fresh":
        env["SRS_TESTS_FRESH_INTERPRETERS"] = "1"
    cmd = readme_test_command()
    load = [round(x, 2) for x in os.getloadavg()]
    t0 = time.perf_counter()
    r = subprocess.run([*cmd, "-p", "no:cacheprovider"], cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    summary = [line for line in r.stdout.splitlines() if re.search(r"\d+ (passed|failed)", line)]
    failed = [line for line in r.stdout.splitlines() if line.startswith(("FAILED", "ERROR"))]
    return {"mode": mode, "wall_s": round(wall, 1), "returncode": r.returncode,
            "pytest": summary[-1].strip("= ") if summary else r.stdout[-500:], "failed": failed,
            "loadavg_before": load}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", nargs="+", choices=["warm", "fresh"], default=["warm", "fresh"])
    ap.add_argument("--repeats", type=int, default=1)
    args = ap.parse_args()
    out = {**run_header(), "test_command": " ".join(readme_test_command()), "runs": []}
    for _ in range(args.repeats):
        for mode in args.modes:
            out["runs"].append(run_suite(mode))
            print(json.dumps(out["runs"][-1]), file=sys.stderr, flush=True)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
