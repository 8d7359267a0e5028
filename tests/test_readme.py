"""The README's code snippet runs as written."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"


def snippet(name: str) -> str:
    text = README.read_text()
    m = re.search(rf"<!-- snippet: {name}.*?-->\s*```python\n(.*?)```", text, re.S)
    assert m, f"snippet {name!r} not found in README.md"
    return m.group(1)


def test_shaping_snippet_runs(capsys):
    pytest.importorskip("gymnasium")
    exec(compile(snippet("shaping"), "README.md", "exec"), {})
    assert capsys.readouterr().out.strip()


def test_readme_commands_match_ci():
    ci = (README.parent / ".ci" / "run").read_text()
    text = README.read_text()
    for cmd in ('pip install -c constraints.txt -e ".[test]"', 'python -m pytest -q -m "not slow"'):
        assert cmd in text and cmd in ci
