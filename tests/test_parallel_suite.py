"""The suite's parallel layout (tests/conftest.py): tests that share a wide fixture run on one worker."""
from __future__ import annotations

from pathlib import Path

from conftest import shared_fixtures

SOURCE = '''
import pytest

@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return 1

@pytest.fixture(scope="session", name="cache")
def _cache():
    return 2

@pytest.fixture
def per_test():
    return 3

@pytest.fixture(scope="function")
def also_per_test():
    return 4
'''


def test_wide_fixtures_are_found_by_name(tmp_path):
    path = tmp_path / "test_x.py"
    path.write_text(SOURCE)
    assert shared_fixtures(path) == {"reference", "cache"}


def test_tests_using_a_module_fixture_share_one_group(request):
    here = Path(__file__).parent
    assert shared_fixtures(here / "test_packaging.py") == {"wheel", "installed"}
    items = [i for i in request.session.items if Path(i.path).name == "test_packaging.py"]
    if not items:  # this file run on its own
        return
    groups = {i.name: [m.args for m in i.iter_markers("xdist_group")] for i in items}
    assert groups["test_the_wheel_carries_the_config_tree_data_and_paper_tables"] == [("test_packaging.py",)]
    assert groups["test_an_editable_install_reads_the_top_level_conf"] == []
