"""Running the package's command-line entry points from tests, each in its own process.

``python -m srs_torchrl.train ...`` spends about 3.4 s importing torch, tensordict (which imports
``torch._dynamo``) and torchrl before it reads its first override; most CLI tests then run well
under a second of work. So by default a test's ``python -m <module> <args>`` runs in a process
forked from a *warm interpreter*: a ``multiprocessing`` fork server started once per pytest
worker that has imported those dependencies (:data:`PRELOAD`) and nothing of the job. The forked
process then does what ``python -W ignore -m <module> <args>`` does: it sets ``sys.argv``, the
working directory, the environment and the warning filter, runs the module as ``__main__``
(``runpy``, the mechanism of ``-m``), exits with its exit status (``sys.exit`` codes, 1 and a
traceback for an uncaught exception, ``-signum`` when killed), and its stdout/stderr are file
descriptors 1 and 2 redirected to files, so C-level output and child processes' output are
captured too. Signals reach it as they reach a fresh interpreter: the fork server gives each child
the SIGINT disposition it started with (Python's handler, or an ignored SIGINT inherited from a
background shell, which a fresh interpreter keeps too). One difference: ``sys.path`` is the pytest
worker's (the ``tests/`` folder included) with the working directory put first, as ``-m`` does.

What a warm process does not test is interpreter start-up itself: an import that fails only in a
fresh interpreter, or an entry point that is not installed. Those are ``tests/test_packaging.py``'s
(a built wheel, real ``subprocess`` runs of ``python -m`` and the console scripts, outside the
repository). ``SRS_TESTS_FRESH_INTERPRETERS=1`` runs every entry point test in a fresh interpreter
(``subprocess``) instead, as the suite did before; both ways pass.
"""
from __future__ import annotations

import atexit
import io
import multiprocessing
import os
import runpy
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import traceback
import warnings
import weakref
from pathlib import Path

# (no fork server, as on Windows: fresh interpreters)
FRESH = (os.environ.get("SRS_TESTS_FRESH_INTERPRETERS", "") not in ("", "0")
         or "forkserver" not in multiprocessing.get_all_start_methods())

# The imports every entry point pays before its own code runs (``python -X importtime``): the fork
# server imports them once. Nothing here reads a config, creates a thread or touches a job.
PRELOAD = ["torch", "tensordict", "torchrl", "torchrl.data", "torchrl.envs", "hydra", "omegaconf",
           "srs_torchrl.training.runner"]

_context = None


def module_cmd(module: str, *args: str) -> list[str]:
    return [sys.executable, "-W", "ignore", "-m", module, *args]


def _warm_context():
    global _context
    if _context is None:
        _context = multiprocessing.get_context("forkserver")
        _context.set_forkserver_preload(PRELOAD)
    return _context


def _run_as_main(module: str, args: list[str], cwd: str | None, env: dict, out: str, err: str) -> None:
    """The forked child: ``python -W ignore -m module *args`` without the interpreter start-up."""
    for fd, path in ((1, out), (2, err)):
        f = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(f, fd)
        os.close(f)
    sys.stdout = io.TextIOWrapper(io.FileIO(1, "w", closefd=False), line_buffering=True)
    sys.stderr = io.TextIOWrapper(io.FileIO(2, "w", closefd=False), line_buffering=True)
    os.environ.clear()
    os.environ.update(env)
    if cwd is not None:
        os.chdir(cwd)
    sys.path.insert(0, os.getcwd())  # -m puts the working directory first on the path
    sys.warnoptions[:] = ["ignore"]
    warnings.simplefilter("ignore")
    sys.argv = [module, *args]  # runpy puts the module's file in argv[0], as -m does
    code: int = 0
    try:
        runpy.run_module(module, run_name="__main__", alter_sys=True)
    except SystemExit as e:  # sys.exit(code): the interpreter's rules for the exit status
        if e.code is None:
            code = 0
        elif isinstance(e.code, int):
            code = e.code
        else:
            print(e.code, file=sys.stderr)
            code = 1
    except KeyboardInterrupt:  # python prints the traceback, then dies of SIGINT (status -2)
        traceback.print_exc()
        code = -signal.SIGINT
    except BaseException:  # noqa: BLE001  (an uncaught exception: traceback and status 1, as python does)
        traceback.print_exc()
        code = 1
    # what an interpreter does at exit: wait for non-daemon threads, run atexit hooks, flush
    for t in threading.enumerate():
        if t is not threading.main_thread() and not t.daemon:
            t.join()
    atexit._run_exitfuncs()  # multiprocessing's children skip them (os._exit); a fresh `python` runs them
    sys.stdout.flush()
    sys.stderr.flush()
    if code < 0:
        signal.signal(-code, signal.SIG_DFL)
        os.kill(os.getpid(), -code)
    os._exit(code & 0xFF)


def _clean_up(stdout, stderr, directory: str) -> None:
    stdout.close()
    stderr.close()
    shutil.rmtree(directory, ignore_errors=True)


class WarmProcess:
    """``python -W ignore -m <module> <args>`` in a process forked from the warm interpreter; the
    subset of :class:`subprocess.Popen` the tests use (``pid``, ``poll``, ``wait``, ``send_signal``,
    ``kill``, ``communicate``, ``returncode``, ``stdout``/``stderr`` readable files).

    Example::

        p = WarmProcess("srs_torchrl.train", ["runs=1", "episodes=5", "hydra.run.dir=/tmp/j"])
        out, err = p.communicate(timeout=60)
        assert p.returncode == 0, err
    """

    def __init__(self, module: str, args, cwd=None):
        self.args = [module, *args]
        self._dir = tempfile.mkdtemp(prefix="warm_")
        self._out, self._err = os.path.join(self._dir, "stdout"), os.path.join(self._dir, "stderr")
        for path in (self._out, self._err):
            open(path, "w").close()  # readable before the child opens them
        self._proc = _warm_context().Process(
            target=_run_as_main, args=(module, list(args), None if cwd is None else str(cwd), dict(os.environ),
                                       self._out, self._err))
        self._proc.start()
        self.pid = self._proc.pid
        self.returncode: int | None = None
        self.stdout = open(self._out)
        self.stderr = open(self._err)
        weakref.finalize(self, _clean_up, self.stdout, self.stderr, self._dir)

    def poll(self) -> int | None:
        if self.returncode is None and not self._proc.is_alive():
            self._proc.join()
            self.returncode = self._proc.exitcode  # -signum when killed, as Popen's
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        self._proc.join(timeout)
        if self.poll() is None:
            raise subprocess.TimeoutExpired(self.args, timeout)
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)

    def communicate(self, timeout: float | None = None) -> tuple[str, str]:
        try:
            self.wait(timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            self.wait()
            raise
        return Path(self._out).read_text(), Path(self._err).read_text()


def start_module(module: str, *args: str, cwd=None):
    """``python -W ignore -m module *args``, started (a warm process, or a fresh one with
    ``SRS_TESTS_FRESH_INTERPRETERS=1``)."""
    if FRESH:
        return subprocess.Popen(module_cmd(module, *args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                cwd=cwd)
    return WarmProcess(module, args, cwd=cwd)


def run_module(module: str, *args: str, timeout: float = 600, cwd=None) -> subprocess.CompletedProcess:
    """``python -W ignore -m module *args`` run to its end (check the result's returncode)."""
    p = start_module(module, *args, cwd=cwd)
    out, err = p.communicate(timeout=timeout)
    return subprocess.CompletedProcess(module_cmd(module, *args), p.returncode, out, err)


def train(*args: str, **kwargs) -> subprocess.CompletedProcess:
    """``python -m srs_torchrl.train *args`` (returns the finished process; check its returncode)."""
    return run_module("srs_torchrl.train", *args, **kwargs)


def run_ok(module: str, *args: str, **kwargs) -> subprocess.CompletedProcess:
    """Runs a module and asserts it succeeded (stderr's tail in the message otherwise)."""
    r = run_module(module, *args, **kwargs)
    assert r.returncode == 0, r.stderr[-3000:]
    return r


def start_and_stop(job: Path, sig, *args: str, after_s: float = 0.3):
    """Starts a training job in ``job``, sends ``sig`` ``after_s`` seconds after its first
    checkpoint appears, and waits for it to end."""
    p = start_module("srs_torchrl.train", *args, f"hydra.run.dir={job}")
    deadline = time.time() + 180
    while not (job / "ckpt" / "last.pt").exists():
        assert p.poll() is None, p.communicate()[1][-2000:]
        assert time.time() < deadline
        time.sleep(0.05)
    time.sleep(after_s)  # some way into the job, between checkpoints
    p.send_signal(sig)
    p.wait(timeout=120)
    return p


def finished_job(tmp_path_factory, *args: str) -> Path:
    """A training job run to its end in a fresh temporary directory (a module fixture's reference)."""
    job = tmp_path_factory.mktemp("ref") / "job"
    r = train(*args, f"hydra.run.dir={job}")
    assert r.returncode == 0, r.stderr[-2000:]
    return job
