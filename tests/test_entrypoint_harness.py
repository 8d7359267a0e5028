"""The warm-process runner of tests/entrypoints.py behaves as ``python -W ignore -m <module>`` does:
the same exit status, stdout and stderr as a fresh interpreter for each way a module can end."""
from __future__ import annotations

import multiprocessing
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from entrypoints import WarmProcess, module_cmd

pytestmark = pytest.mark.skipif("forkserver" not in multiprocessing.get_all_start_methods(),
                                reason="no fork server here: the entry point tests use fresh interpreters")

PROBE = '''
import atexit, os, sys, warnings
how = sys.argv[1]
atexit.register(lambda: print("atexit ran", flush=True))
warnings.warn("a warning -W ignore hides")
print("argv", sys.argv[1:], "cwd first on path", sys.path[0] == os.getcwd(), "main", __name__)
print("ENV", os.environ.get("PROBE_VALUE"))
os.write(1, b"fd 1 written directly\\n")
os.write(2, b"fd 2 written directly\\n")
sys.stdout.flush()
if how == "exit3":
    sys.exit(3)
if how == "exit_text":
    sys.exit("a message for stderr")
if how == "raise":
    raise ValueError("uncaught")
if how == "interrupt":
    raise KeyboardInterrupt
if how == "wait":
    import time
    print("waiting", flush=True)
    time.sleep(60)
'''


@pytest.fixture
def probe(tmp_path, monkeypatch):
    (tmp_path / "srs_probe_module.py").write_text(PROBE)
    monkeypatch.setenv("PROBE_VALUE", "from the caller")
    return tmp_path


def fresh(cwd, *args):
    r = subprocess.run(module_cmd("srs_probe_module", *args), cwd=cwd, capture_output=True, text=True, timeout=60)
    return r.returncode, r.stdout, r.stderr


def warm(cwd, *args):
    p = WarmProcess("srs_probe_module", args, cwd=cwd)
    out, err = p.communicate(timeout=60)
    return p.returncode, out, err


def last_line(text: str) -> str:
    return text.strip().splitlines()[-1]


@pytest.mark.parametrize("how", ["ok", "exit3", "exit_text", "raise", "interrupt"])
def test_a_warm_process_ends_as_a_fresh_interpreter_does(probe, how):
    f, w = fresh(probe, how), warm(probe, how)
    assert w[0] == f[0], (w, f)
    assert w[1] == f[1]  # stdout, atexit output included
    assert "a warning" not in w[2]
    # stderr: the same written lines and the same last line (the traceback's file names differ: runpy frames)
    assert w[2].startswith("fd 2 written directly\n") and f[2].startswith("fd 2 written directly\n")
    assert last_line(w[2]) == last_line(f[2])


def interrupted(p, wait_s: float = 5.0):
    """SIGINT once the probe waits; its exit status, or None if it is still running ``wait_s`` later
    (an inherited ignored SIGINT, as under a shell's ``&``, is kept by a fresh python too)."""
    deadline = time.time() + 60
    while "waiting" not in Path(p.stdout.name if isinstance(p, WarmProcess) else p.out).read_text():
        assert p.poll() is None and time.time() < deadline
        time.sleep(0.02)
    p.send_signal(signal.SIGINT)
    try:
        return p.wait(timeout=wait_s)
    except subprocess.TimeoutExpired:
        return None
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(timeout=30)


def test_signals_reach_a_warm_process_as_a_fresh_one(probe):
    with open(probe / "fresh.out", "w") as out:
        f = subprocess.Popen(module_cmd("srs_probe_module", "wait"), cwd=probe, stdout=out, stderr=subprocess.DEVNULL)
        f.out = probe / "fresh.out"
        fresh_code = interrupted(f)
    w = WarmProcess("srs_probe_module", ["wait"], cwd=probe)
    assert interrupted(w) == fresh_code  # -SIGINT (KeyboardInterrupt, then death by SIGINT), or ignored by both
    if fresh_code is not None:
        assert "KeyboardInterrupt" in w.stderr.read()
    q = WarmProcess("srs_probe_module", ["wait"], cwd=probe)
    os.kill(q.pid, signal.SIGKILL)
    assert q.wait(timeout=30) == -signal.SIGKILL


def test_the_warm_interpreter_is_forked_not_this_one(probe):
    p = WarmProcess("srs_probe_module", ["ok"], cwd=probe)
    p.communicate(timeout=60)
    assert p.pid != os.getpid() and sys.modules.get("srs_probe_module") is None
