"""`python -m srs_torchrl.audit`: the exact policy-invariance report, through its real entry point."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path


def audit(tmp_path: Path, *args: str):
    job = tmp_path / "audit"
    r = subprocess.run([sys.executable, "-W", "ignore", "-m", "srs_torchrl.audit", *args, f"hydra.run.dir={job}"],
                       capture_output=True, text=True, timeout=300)
    report = json.loads((job / "audit.json").read_text()) if (job / "audit.json").is_file() else None
    return r, report


def test_default_hsrs_is_invariant(tmp_path):
    r, rep = audit(tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "VERDICT: INVARIANT" in r.stdout
    assert rep["invariant"] is True and rep["q_shifted_by_phi"] is True
    assert (rep["shaping"], rep["potential"], rep["terminal_potential"]) == ("hsrs", "counter", "zero")
    assert rep["eta"] == 0.01 and rep["gamma"] == 0.99
    assert sorted(s["label"] for s in rep["series"]) == [2, 3, 4, 6, 7, 9, 10, 11, 12, 13]
    for s in rep["series"]:
        assert s["policy_agrees"] and s["states_differ"] == 0 and s["reachable_states_differ"] == 0
        assert s["product_states"] == 104 * 3 and s["states_compared"] == 103 * 3
        assert s["max_q_deviation"] < 1e-8 and s["v_start_diff"] < 1e-8
        assert abs(s["start_value_loss"]) < 1e-8 and 0 < s["v_start"] < 1
    by_label = {s["label"]: s for s in rep["series"]}
    assert by_label[10]["subgoals"] == [25, 62] and by_label[10]["edges"] is None


def test_never_zeroed_terminal_potential_with_large_eta_breaks_invariance(tmp_path):
    # Two of the participants' series (a user file, to keep the test fast): the full human set
    # gives the same verdict (`python -m srs_torchrl.audit shaping.terminal_potential=authors shaping.eta=100`).
    sg = tmp_path / "two.csv"
    sg.write_text("series,order,state\n10,1,25\n10,2,62\n3,1,51\n3,2,88\n")
    r, rep = audit(tmp_path, f"shaping.subgoals={sg}", "shaping.terminal_potential=authors", "shaping.eta=100")
    assert r.returncode == 0, r.stderr[-3000:]  # a report, not a failure
    assert "VERDICT: NOT INVARIANT" in r.stdout
    assert rep["invariant"] is False and rep["q_shifted_by_phi"] is False
    assert rep["eta"] == 100.0 and rep["terminal_potential"] == "authors"
    assert [s["label"] for s in rep["series"]] == [10, 3]
    for s in rep["series"]:
        assert not s["policy_agrees"] and s["reachable_states_differ"] > 0
        assert s["max_q_deviation"] > 1.0  # the goal pays gamma * eta * count on top
        assert s["v_start_shaped"] > s["v_start"] + 100  # ~ gamma^T * 100 * 2
        assert s["start_value_loss"] > 0  # following the shaped optimum costs true return
    assert rep["max_v_start_diff"] == max(s["v_start_diff"] for s in rep["series"])


def test_no_shaping_is_trivially_invariant_and_pinball_is_refused(tmp_path):
    r, rep = audit(tmp_path, "shaping=none")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "VERDICT: INVARIANT" in r.stdout and "trivially" in r.stdout
    assert rep["invariant"] is True and rep["series"] == []
    r, rep = audit(tmp_path / "pinball", "env=pinball")
    assert r.returncode == 2 and rep is None
    assert "not tabular" in r.stderr and "env=fourrooms" in r.stderr
