"""The package as a user installs it: a built wheel carries the Hydra config tree, the data files
and the paper's tables, and its entry points run from a directory outside the repository with
the wheel alone on the path (its dependencies taken from this environment)."""
from __future__ import annotations

import configparser
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
# What a build reads: the sdist's content (setuptools collects the rest from these).
SOURCES = ["pyproject.toml", "setup.py", "README.md", "srs_torchrl", "conf"]


def run(args: list[str], cwd: Path, env: dict | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    r = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{args}\n{r.stdout[-2000:]}\n{r.stderr[-3000:]}"
    return r


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """A wheel built from a copy of the working tree (the repository itself stays untouched)."""
    pytest.importorskip("setuptools", minversion="77")  # the build backend, without build isolation
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    for name in SOURCES:
        path = REPO / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"))
        else:
            shutil.copy2(path, src / name)
    # No build isolation: setuptools from this environment, so the test needs no index.
    run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(tmp / "dist"),
         str(src)], cwd=tmp)
    (whl,) = (tmp / "dist").glob("srs_torchrl-*.whl")
    return whl


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> tuple[Path, dict, Path]:
    """The wheel installed into a fresh target; (target, environment, a directory outside the repo)."""
    tmp = tmp_path_factory.mktemp("installed")
    target = tmp / "site"
    run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(wheel)], cwd=tmp)
    env = dict(os.environ, PYTHONPATH=str(target), PYTHONWARNINGS="ignore", MPLBACKEND="Agg")
    elsewhere = tmp / "elsewhere"
    elsewhere.mkdir()
    return target, env, elsewhere


def test_the_wheel_carries_the_config_tree_data_and_paper_tables(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    conf = sorted(p.relative_to(REPO / "conf").as_posix() for p in (REPO / "conf").rglob("*.yaml"))
    assert conf and "config.yaml" in conf
    missing = [c for c in conf if f"srs_torchrl/conf/{c}" not in names]
    assert not missing, f"config files missing from the wheel: {missing}"
    # every file of the package: modules, subgoal files, maps, the paper's tables (and any new asset)
    package = sorted(p.relative_to(REPO).as_posix() for p in (REPO / "srs_torchrl").rglob("*")
                     if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc")
    assert "srs_torchrl/data/paper/results.csv" in package
    missing = [f for f in package if f not in names]
    assert not missing, f"package files missing from the wheel (package-data in pyproject.toml?): {missing}"
    (entry_points,) = [n for n in names if n.endswith(".dist-info/entry_points.txt")]
    scripts = configparser.ConfigParser()
    scripts.read_string(zipfile.ZipFile(wheel).read(entry_points).decode())
    assert dict(scripts["console_scripts"]) == {"srs-train": "srs_torchrl.train:main",
                                                "srs-report": "srs_torchrl.report:main",
                                                "srs-audit": "srs_torchrl.audit:main"}


def test_an_editable_install_reads_the_top_level_conf():
    import srs_torchrl
    from srs_torchrl.config_dir import CONF_DIR

    if Path(srs_torchrl.__file__).resolve().parent != REPO / "srs_torchrl":
        pytest.skip("srs_torchrl is not imported from this checkout")
    assert Path(CONF_DIR) == REPO / "conf"


def test_entry_points_run_from_the_installed_wheel_outside_the_repo(installed, tmp_path):
    target, env, elsewhere = installed
    where = run([sys.executable, "-c", "import srs_torchrl, srs_torchrl.config_dir as c; "
                 "print(srs_torchrl.__file__); print(c.CONF_DIR)"], cwd=elsewhere, env=env).stdout.split()
    assert Path(where[0]).is_relative_to(target) and Path(where[1]) == target / "srs_torchrl" / "conf", where

    # the console script and the packaged config
    cfg = run([str(target / "bin" / "srs-train"), "--cfg", "job", "env=pinball"], cwd=elsewhere, env=env).stdout
    assert "name: pinball" in cfg and "max_steps: 10000" in cfg

    # a tiny job: the shipped human series of four-rooms, the outputs outside the repository
    job = tmp_path / "job"
    run([sys.executable, "-m", "srs_torchrl.train", "runs=1", "episodes=5", "env.max_steps=50", "logger=none",
         "progress=false", f"hydra.run.dir={job}"], cwd=elsewhere, env=env)
    assert (job / "summary.json").is_file() and (job / "episodes.csv").is_file()
    assert not (elsewhere / "outputs").exists()

    # the report beside the paper's own numbers (the packaged results.csv)
    out = tmp_path / "report"
    text = run([sys.executable, "-m", "srs_torchrl.report", str(job), "--out", str(out)], cwd=elsewhere,
               env=env).stdout
    assert (out / "report.md").is_file() and "| HSRS | paper |" in text

    audit = tmp_path / "audit"
    r = run([sys.executable, "-m", "srs_torchrl.audit", "shaping=none", f"hydra.run.dir={audit}"], cwd=elsewhere,
            env=env)
    assert "VERDICT: INVARIANT" in r.stdout and (audit / "audit.json").is_file()
    for script in ("srs-train", "srs-report", "srs-audit"):
        assert (target / "bin" / script).is_file()
