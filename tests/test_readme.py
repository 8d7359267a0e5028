"""The README's snippets run as written, and CI runs the README's commands."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"


def snippet(name: str, lang: str = "python") -> str:
    text = README.read_text()
    m = re.search(rf"<!-- snippet: {name}.*?-->\s*```{lang}\n(.*?)```", text, re.S)
    assert m, f"snippet {name!r} not found in README.md"
    return m.group(1)


def test_shaping_snippet_runs(capsys):
    pytest.importorskip("gymnasium")
    exec(compile(snippet("shaping"), "README.md", "exec"), {})
    assert capsys.readouterr().out.strip()


def test_env_preset_snippet_composes_from_its_own_config_dir(tmp_path):
    from hydra import compose, initialize_config_dir

    from srs_torchrl.train import CONF_DIR

    (tmp_path / "env").mkdir()
    (tmp_path / "env" / "fourrooms_slip.yaml").write_text(snippet("env-preset", "yaml"))
    assert "--config-dir my_conf env=fourrooms_slip agent=fourrooms" in README.read_text()
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[f"hydra.searchpath=[file://{tmp_path}]", "env=fourrooms_slip",
                                           "agent=fourrooms", "output_dir=/tmp/unused"])
    assert (cfg.env.name, cfg.env.max_steps, cfg.env.episodes) == ("fourrooms", 500, 1000)
    assert cfg.env.slip == pytest.approx(1 / 3)


TEST_COMMAND = 'python -m pytest -q -n auto --dist loadgroup -m "not slow"'


def test_readme_commands_match_ci():
    ci = (README.parent / ".ci" / "run").read_text()
    text = README.read_text()
    for cmd in ('pip install -c constraints.txt -e ".[test]"', TEST_COMMAND):
        assert cmd in text and cmd in ci
    # every quoted test command is the parallel one (the set-up block and anything citing it)
    quoted = re.findall(r"python -m pytest[^\n`]*", text)
    assert quoted and all("-n auto" in q for q in quoted), quoted


def first_run_table() -> dict[str, list[float]]:
    """The README's first-run table: {"this run": [...], "paper (S.D.)": [...]} (means only)."""
    text = README.read_text()
    m = re.search(r"<!-- first-run: fourrooms hsrs.*?-->.*?(\|[^\n]*\n\|[-|]+\n(?:\|[^\n]*\n)+)", text, re.S)
    assert m, "the first-run table is not in README.md"
    rows = {}
    for line in m.group(1).strip().splitlines()[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0]] = [float(c.split()[0]) for c in cells[1:]]
    return rows


def test_the_first_run_table_is_the_committed_reproduction_and_the_paper():
    """The README's numbers are those of the committed default job (docs/results/fourrooms_authors,
    the same config as `python -m srs_torchrl.train`, tests/test_config.py) and of the paper."""
    import csv
    import gzip
    import json

    rows = first_run_table()
    job = README.parent / "docs" / "results" / "fourrooms_authors" / "jobs" / "1_fourrooms_hsrs_seed0"
    summary = json.loads(gzip.decompress((job / "summary.json.gz").read_bytes()))
    ours = [summary["time_to_threshold"][t]["mean"] for t in ("500", "300", "100", "50")]
    ours.append(summary["asymptotic_steps"]["mean"])
    assert rows["this run"] == pytest.approx(ours, abs=0.006)
    paper = {(r["metric"], r["threshold"]): float(r["mean"]) for r in
             csv.DictReader((README.parent / "srs_torchrl" / "data" / "paper" / "results.csv").open())
             if r["domain"] == "fourrooms" and r["method"] == "HSRS"}
    want = [paper[("time_to_threshold_episodes", t)] for t in ("500", "300", "100", "50")]
    assert rows["paper (S.D.)"] == pytest.approx([*want, paper[("asymptotic_steps", "")]])


def test_a_small_default_run_agrees_with_the_first_run_table(tmp_path):
    """A tenth of the default job (10 runs per series: 100 envs) lands within four standard errors
    of the README's first-run means at 100 and 50 steps."""
    from hydra import compose, initialize_config_dir

    from srs_torchrl.train import CONF_DIR
    from srs_torchrl.training.runner import run_job

    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[f"output_dir={tmp_path}", "runs=10", "logger=none", "progress=false"])
    summary = run_job(cfg)
    rows = first_run_table()["this run"]
    for i, thr in ((2, "100"), (3, "50")):
        got = summary["time_to_threshold"][thr]
        assert got["never_reached"] == 0
        se = got["sd"] / 100 ** 0.5
        assert abs(got["mean"] - rows[i]) < 4 * se, (thr, got, rows[i])


def test_the_pinball_first_run_line_is_the_committed_reproduction():
    """The README quotes the line `env=pinball shaping=hsrs` ends with; the committed HSRS job of
    docs/results/pinball_authors is that job (same config and seed: tests/test_config.py)."""
    import gzip
    import json

    text = " ".join(README.read_text().split())
    job = README.parent / "docs" / "results" / "pinball_authors" / "jobs" / "1_pinball_hsrs_seed0"
    summary = json.loads(gzip.decompress((job / "summary.json.gz").read_bytes()))
    ttt = summary["time_to_threshold"]
    line = ", ".join(f"{t}: {ttt[t]['mean']:.2f} ({ttt[t]['never_reached']} never)" for t in ("3000", "2000", "1000", "500"))
    assert f"time to threshold {line}; asymptotic {summary['asymptotic_steps']['mean']:.2f} steps" in text
    capped = " / ".join(f"{ttt[t]['mean_capped']:.1f}" for t in ("3000", "2000", "1000", "500"))
    assert f"paper's convention: {capped} episodes" in text
