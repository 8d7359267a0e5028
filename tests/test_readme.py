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
    (tmp_path / "env" / "fourrooms_noslip.yaml").write_text(snippet("env-preset", "yaml"))
    assert "--config-dir my_conf env=fourrooms_noslip agent=fourrooms" in README.read_text()
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[f"hydra.searchpath=[file://{tmp_path}]", "env=fourrooms_noslip",
                                           "agent=fourrooms", "output_dir=/tmp/unused"])
    assert (cfg.env.name, cfg.env.slip, cfg.env.max_steps, cfg.env.episodes) == ("fourrooms", 0.0, 500, 1000)


TEST_COMMAND = 'python -m pytest -q -n auto --dist loadgroup -m "not slow"'


def test_readme_commands_match_ci():
    ci = (README.parent / ".ci" / "run").read_text()
    text = README.read_text()
    for cmd in ('pip install -c constraints.txt -e ".[test]"', TEST_COMMAND):
        assert cmd in text and cmd in ci
    # every quoted test command is the parallel one (the set-up block and anything citing it)
    quoted = re.findall(r"python -m pytest[^\n`]*", text)
    assert quoted and all("-n auto" in q for q in quoted), quoted
