"""Suite-wide settings: one torch thread per process, and xdist groups for shared fixtures.

The README's command runs the suite on every core (``-n auto --dist loadgroup``). A module- or
session-scoped fixture (a reference training job, say) would be built once per worker that runs
one of its tests; the tests that use one are marked ``xdist_group(<file>)`` here, so one worker
runs them all and builds it once. Every other test is scheduled on its own.
"""
from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest
import torch

# The batched ops in these tests are tiny; extra intra-op threads only contend on 2 cores.
torch.set_num_threads(1)

SHARED_SCOPES = {"module", "package", "session"}


@functools.cache
def shared_fixtures(path: Path) -> frozenset[str]:
    """The fixtures a test file defines with a scope wider than one test (read from its source;
    ``tests/test_parallel_suite.py`` checks it)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.FunctionDef):
            continue
        for deco in node.decorator_list:
            if not isinstance(deco, ast.Call):
                continue
            kw = {k.arg: k.value.value for k in deco.keywords if isinstance(k.value, ast.Constant)}
            if kw.get("scope") in SHARED_SCOPES:
                names.add(kw.get("name") or node.name)
    return frozenset(names)


def pytest_collection_modifyitems(config, items):
    for item in items:
        path = Path(item.path)
        if path.suffix == ".py" and shared_fixtures(path) & set(item.fixturenames):
            item.add_marker(pytest.mark.xdist_group(path.name))
