"""Injects known bugs, one at a time, into a scratch copy of the package and counts the ones the
pinball kernel's tests catch (issue 25: the suite of the commit before caught 2 of these 9).

    python benchmarks/inject_kernel_bugs.py [--tests tests/test_kernel_stepwise.py ...]

Each bug is a textual change of the numba pinball kernel or of a scalar twin it calls; the script
checks that the text it replaces exists (so a refactor that moves a rule fails loudly here), runs
the tests on the scratch copy (``python -m pytest -x``) and prints one line per bug.
"""
from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
K = "srs_torchrl/training/domains/pinball/kernel.py"
AC = "srs_torchrl/agents/linear_actor_critic.py"

#: name -> (file, text, replacement)
BUGS = {
    "actor sign": (AC, "pi[b] = actor_lr * k * signal", "pi[b] = -actor_lr * k * signal"),
    "no gamma": (AC, "td0_target_one(reward, v_next, terminated, rates.gamma)",
                 "td0_target_one(reward, v_next, terminated, 1.0)"),
    "phi(s') in the update": (K, "td = ac_update(th, wv, ph, act,", "td = ac_update(th, wv, fnext, act,"),
    "the learner given the unshaped reward": (K, "value, v_next, shaped, reached, rates)",
                                              "value, v_next, reward, reached, rates)"),
    "truncation as termination": (K, "value, v_next, shaped, reached, rates)", "value, v_next, shaped, done, rates)"),
    "terminal Phi not zeroed": (K, "shaping_term_one(pot, pot_next, reached, sh.gamma, sh.zero_terminal)",
                                "shaping_term_one(pot, pot_next, False, sh.gamma, sh.zero_terminal)"),
    "Phi not reset": (K, "nd, cnt, pot = sh.node0[e], sh.count0[e], sh.phi0[e]",
                      "nd, cnt, pot = sh.node0[e], sh.count0[e], pot_next"),
    "Q(s', a) for Q(s', a')": (K, "v_next = _linear(fnext, wv, a_prime if rates.paper else 0)",
                               "v_next = _linear(fnext, wv, act if rates.paper else 0)"),
    "no fresh a' at a truncation": (K, "a_prime = softmax_sample(lg_n, dr.u_pol[ri, j, 1], tmp) if truncated else a_next",
                                    "a_prime = a_next"),
}
TESTS = ["tests/test_kernel_stepwise.py", "tests/test_scalar_rules.py", "tests/test_pinball_kernel.py"]


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--tests", nargs="+", default=TESTS)
    args = p.parse_args()
    caught = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name, (path, old, new) in BUGS.items():
            scratch = Path(tmp) / "tree"
            shutil.rmtree(scratch, ignore_errors=True)
            for part in ("srs_torchrl", "tests", "conf", "pyproject.toml"):
                src = ROOT / part
                (shutil.copytree if src.is_dir() else shutil.copy)(src, scratch / part,
                                                                    **({"ignore": shutil.ignore_patterns("__pycache__")}
                                                                       if src.is_dir() else {}))
            text = (scratch / path).read_text()
            if text.count(old) != 1:
                raise SystemExit(f"{name}: {old!r} not found once in {path}")
            (scratch / path).write_text(text.replace(old, new))
            r = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *args.tests],
                               cwd=scratch, capture_output=True, text=True)
            failed = r.returncode != 0
            caught += failed
            first = next((ln for ln in r.stdout.splitlines() if ln.startswith("FAILED")), "")
            print(f"{'caught' if failed else 'MISSED'}  {name:40s} {first[:110]}", flush=True)
    print(f"{caught} of {len(BUGS)} injected bugs caught by {' '.join(args.tests)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
