"""`python -m srs_torchrl.audit`: the exact policy-invariance report, through its real entry point."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from entrypoints import run_module


def audit(tmp_path: Path, *args: str):
    job = tmp_path / "audit"
    r = run_module("srs_torchrl.audit", *args, f"hydra.run.dir={job}", timeout=300)
    report = json.loads((job / "audit.json").read_text()) if (job / "audit.json").is_file() else None
    return r, report


def test_default_hsrs_is_invariant(tmp_path):
    r, rep = audit(tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "VERDICT: INVARIANT" in r.stdout
    assert rep["invariant"] is True and rep["q_shifted_by_phi"] is True
    assert (rep["shaping"], rep["potential"], rep["terminal_potential"]) == ("hsrs", "counter", "zero")
    assert rep["eta"] == 0.1 and rep["gamma"] == 0.99  # the default: the authors' code value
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
    r, rep = audit(tmp_path, f"shaping.subgoals={sg}", "shaping.terminal_potential=authors", "shaping.eta=100",
                   "env.slip=0.3333333333333333")  # with slip (the text's): the changed states are reachable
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


def test_the_audit_covers_a_partial_order_with_several_roots(tmp_path, monkeypatch):
    """No subgoal file names a partial order (the CSVs are totally ordered), so the config's
    series is replaced in-process: a DAG whose roots are the start cell 0 and the hallway 51, with
    the hallway 88 after both. The audit solves the MDP over (cell, set achieved)."""
    from hydra import compose, initialize_config_dir

    import srs_torchrl.audit as audit_mod
    from srs_torchrl.config import register_configs
    from srs_torchrl.config_dir import CONF_DIR
    from srs_torchrl.shaping import SubgoalSeries

    register_configs()
    dag = SubgoalSeries.partial_order([[0], [51], [88]], edges=[(0, 2), (1, 2)], label=7)
    monkeypatch.setattr(audit_mod, "build_series", lambda cfg, env: (dag, {}))
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[f"output_dir={tmp_path}", "shaping.eta=10"])
    rep = audit_mod.audit(cfg)
    assert rep["verdict"].startswith("INVARIANT:"), rep["verdict"]
    assert rep["invariant"] is True and rep["q_shifted_by_phi"] is True and rep["max_q_deviation"] < 1e-8
    (row,) = rep["series"]
    assert row["label"] == 7 and row["order"] == "partial" and row["edges"] == [[0, 2], [1, 2]]
    assert row["abstract_states"] == 5  # {}, {0}, {1}, {0, 1}, {0, 1, 2}
    assert row["v_start_shaped"] == pytest.approx(row["v_start"] - 10.0, abs=1e-8)  # the start cell counts
    assert "0-51-88 partial [[0, 2], [1, 2]]" in audit_mod.format_table(rep)


def test_the_audit_lists_unachievable_subgoals_for_any_env(tmp_path):
    """The shipped pinball random series hold three centres inside obstacles (series 2, 6, 8): the
    audit names them before refusing the (tabular-only) invariance check; four-rooms' are all fine."""
    r, rep = audit(tmp_path / "pinball", "env=pinball", "shaping=rsrs")
    assert r.returncode == 2 and "SUBGOALS: 3 cannot be achieved as placed" in r.stdout
    for where in ("series 2 subgoal 1", "series 6 subgoal 1", "series 8 subgoal 2"):
        assert where in r.stdout
    assert "series 2 subgoal 1 at (0.8596, 0.3436): centre inside an obstacle" in r.stdout
    r, rep = audit(tmp_path / "pinball_h", "env=pinball", "shaping=hsrs")
    assert "SUBGOALS: every subgoal lies in free space and can be reached" in r.stdout
    r, rep = audit(tmp_path / "fr", "shaping=rsrs")
    assert r.returncode == 0 and rep["unachievable_subgoals"] == []
    assert "SUBGOALS: every subgoal lies in free space" in r.stdout
