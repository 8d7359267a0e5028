"""The scoring conventions against independent re-writings of the authors' analysis scripts.

The references below follow ``takato86/analyze_result`` line by line (pandas ``rolling`` for
pinball, plain loops for four-rooms), so that our vectorised rule is checked against their code's
semantics, not against itself.
"""
import math

import numpy as np
import pandas as pd
import pytest
import torch

from srs_torchrl.metrics import summarize_episodes, time_to_threshold
from srs_torchrl.metrics.conventions import SCORING_RULES, scoring_rule


def authors_pinball_ttt(curve: np.ndarray, threshold: float) -> int:
    """``pinball/analyze.py:get_time_to_threshold`` for one run's steps per episode."""
    v_list = pd.DataFrame(curve).rolling(window=10, min_periods=5).mean().values.tolist()
    time_to_threshold = len(v_list)
    for step, row in enumerate(v_list[5:]):
        if row[0] <= threshold:
            time_to_threshold = step + 1
            break
    return time_to_threshold


def authors_fourrooms_ttt(recorded: np.ndarray, threshold: float) -> int:
    """``fourrooms/analyze.py:calc_time_to_threshold`` on the values their runner records."""
    for step, value in enumerate(recorded):
        if int(value) < threshold:
            return step + 1
    return 1000


def pinball_like_curves(rng, runs=40, episodes=250):
    """Episode lengths that fall from the 10000 cap towards a few hundred, with noise and caps."""
    t = np.arange(episodes)
    base = 10000 * np.exp(-t[None, :] / rng.uniform(5, 120, (runs, 1))) + rng.uniform(150, 900, (runs, 1))
    steps = np.minimum(10000, np.round(base * rng.lognormal(0, 0.5, (runs, episodes))))
    steps[rng.random((runs, episodes)) < 0.05] = 10000  # time-outs anywhere
    return steps


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pinball_authors_rule_equals_their_script(seed):
    rng = np.random.default_rng(seed)
    steps = pinball_like_curves(rng)
    rule = SCORING_RULES["pinball"]["authors"]
    thresholds = [9000, 5000, 3000, 2000, 1000, 500, 300]
    ours = rule.time_to_threshold(torch.from_numpy(steps), None, thresholds).numpy()
    for r in range(steps.shape[0]):
        for j, thr in enumerate(thresholds):
            ref = authors_pinball_ttt(steps[r], thr)
            got = 250 if math.isnan(ours[r, j]) else ours[r, j]  # their never-reached = len(v_list)
            assert got == ref, (r, thr)
    # the asymptote: episode 250 alone (n_window=1, episode=250: values[249:250])
    np.testing.assert_array_equal(rule.asymptotic(torch.from_numpy(steps)).numpy(), steps[:, 249])


def test_pinball_authors_rule_can_cross_before_a_full_window():
    """Episodes 6-9 are averaged over the episodes so far: a crossing there exists only for them."""
    steps = torch.tensor([[400.0] * 250])
    rule, ours = SCORING_RULES["pinball"]["authors"], scoring_rule("pinball", {"smoothing": 10, "asymptotic_window": 50})
    assert rule.time_to_threshold(steps, None, [500]).item() == 1  # episode 6, time 6 - 5
    assert ours.time_to_threshold(steps, None, [500]).item() == 10  # the first full window


@pytest.mark.parametrize("seed", [0, 1])
def test_fourrooms_authors_rule_gives_our_times_and_their_asymptote(seed):
    rng = np.random.default_rng(seed)
    moves = rng.integers(20, 1001, (50, 1000)).astype(float)
    moves[:, 500:] = rng.integers(20, 60, (50, 500))
    goal = torch.from_numpy(moves < 1000)  # a 1000-move episode is a time-out
    rule = SCORING_RULES["fourrooms"]["authors"]
    thresholds = [500, 300, 100, 50, 21]
    theirs = rule.time_to_threshold(torch.from_numpy(moves), goal, thresholds).numpy()
    mine = time_to_threshold(torch.from_numpy(moves), thresholds, 1, goal).numpy()
    np.testing.assert_array_equal(theirs, mine)  # recorded < thr  <=>  moves <= thr, per run
    recorded = moves - 1  # fourroom/__main__.py appends the 0-based index of the last step
    for r in range(moves.shape[0]):
        for j, thr in enumerate(thresholds):
            got = 1000 if math.isnan(theirs[r, j]) else theirs[r, j]
            assert got == authors_fourrooms_ttt(recorded[r], thr)
    # load_asymptotic_performances: the mean recorded value of episodes 991-1000
    np.testing.assert_allclose(rule.asymptotic(torch.from_numpy(moves)).numpy(), recorded[:, 990:].mean(1))


def test_summary_carries_both_conventions_and_the_headline_follows_the_config():
    rng = np.random.default_rng(3)
    steps = torch.from_numpy(pinball_like_curves(rng, runs=12))
    series = torch.arange(12) % 3
    m = {"thresholds": [3000, 500], "smoothing": 10, "asymptotic_window": 50}
    s = summarize_episodes(steps, series, "pinball", m)
    assert s["convention"] == "ours" and set(s["conventions"]) == {"ours", "authors"}
    assert s["time_to_threshold"] == s["conventions"]["ours"]["time_to_threshold"]
    a = summarize_episodes(steps, series, "pinball", {**m, "convention": "authors"})
    assert a["convention"] == "authors"
    assert a["time_to_threshold"] == s["conventions"]["authors"]["time_to_threshold"]
    assert [r["time_to_threshold"] for r in a["per_run"]] == \
        [r["time_to_threshold"] for r in s["conventions"]["authors"]["per_run"]]
    assert a["asymptotic_steps"]["mean"] == pytest.approx(steps[:, -1].double().mean().item())
    assert [r["series"] for r in a["per_run"]] == series.tolist()


def test_an_unknown_convention_names_the_key_and_the_choices():
    with pytest.raises(ValueError, match=r"env.metrics.convention='theirs'.*\['ours', 'authors'\]"):
        scoring_rule("pinball", {"smoothing": 10, "asymptotic_window": 50, "convention": "theirs"})
    with pytest.raises(ValueError, match=r"pickplace is scored under \['ours'\]"):
        scoring_rule("pickplace", {"smoothing": 1, "asymptotic_window": 11}, "authors")


def test_a_job_with_an_unknown_convention_stops_before_training():
    from tests.test_config import make

    from srs_torchrl.training.runner import check_config

    check_config(make(["env=pinball", "env.metrics.convention=authors"]))
    with pytest.raises(ValueError, match="env.metrics.convention='paper'"):
        check_config(make(["env=pinball", "env.metrics.convention=paper"]))


def test_rescore_adds_the_conventions_to_an_old_summary_and_refuses_a_changed_one(tmp_path):
    import json

    from tests.entrypoints import run_ok

    from srs_torchrl.metrics.rescore import main as rescore

    job = tmp_path / "job"
    run_ok("srs_torchrl.train", "env=pinball", "runs=1", "episodes=3", "env.max_steps=200", "progress=false",
           "logger=none", f"hydra.run.dir={job}")
    fresh = json.loads((job / "summary.json").read_text())
    old = {k: v for k, v in fresh.items() if k not in ("conventions", "convention")}  # as jobs before the key
    (job / "summary.json").write_text(json.dumps(old))
    assert rescore([str(job)]) == 0
    again = json.loads((job / "summary.json").read_text())
    assert again["conventions"] == fresh["conventions"] and again["wall_s"] == fresh["wall_s"]
    assert again["rescored"] == "srs_torchrl.metrics.rescore"
    old["per_run"][0]["asymptotic_steps"] += 1.0  # a summary that does not match its episodes
    (job / "summary.json").write_text(json.dumps(old))
    assert rescore([str(job)]) == 2
    assert json.loads((job / "summary.json").read_text()) == old  # nothing written
