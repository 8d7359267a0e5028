"""Checkpoints of a training job: everything needed to continue bit-identically on CPU, and the
stops that write one (SIGINT, SIGTERM, SIGUSR2) or keep the last one (a non-finite value).

SIGTERM is what Slurm (and ``kill``) sends a job before it ends it (at preemption, at the time
limit, on ``scancel``); SIGUSR2 is what submitit has Slurm send ``signal_delay_s`` before the time
limit (``--signal=USR2@...``) and on preemption. Both stop a job as Ctrl-C does: after the current
batch, with a checkpoint. The handler that was installed before the job (submitit's, in a
submitit job: it requeues the job on SIGUSR2) is handed the signal afterwards
(:meth:`Interrupted.pass_on`), once the checkpoint is on disk.
"""
from __future__ import annotations

import os
import signal
import time
from contextlib import contextmanager
from pathlib import Path

import torch

__all__ = ["Checkpointer", "Interrupted", "NonFiniteError", "STOP_SIGNALS", "StopSignals", "catch_sigint",
           "catch_stop_signals", "env_generators"]

#: The signals that stop a job at its next clean point with a checkpoint.
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGUSR2") if hasattr(signal, name))


class Interrupted(Exception):
    """A stop signal (``signum``) stopped the job after its current batch; a checkpoint was written.

    ``previous`` is the handler that signal had before the job (``signal.SIG_DFL``, Python's
    ``default_int_handler``, or a scheduler's: submitit's requeues the job).

    Examples:
        >>> e = Interrupted("after 10 env steps", signal.SIGTERM, previous=signal.SIG_DFL)
        >>> e.exit_code, e.pass_on()  # the default handler is not a function: nothing to pass on
        (143, None)
    """

    def __init__(self, message: str, signum: int = signal.SIGINT, previous=None):
        super().__init__(message)
        self.signum, self.previous = int(signum), previous

    @property
    def exit_code(self) -> int:
        """The shell's code of a process ended by the signal: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + self.signum

    def pass_on(self) -> None:
        """Calls the handler the signal had before the job, if it was a Python function other than
        Ctrl-C's ``KeyboardInterrupt`` (in a submitit job, SIGUSR2's requeues the job and exits)."""
        handler = self.previous
        if callable(handler) and handler is not signal.default_int_handler:
            handler(self.signum, None)


class NonFiniteError(FloatingPointError):
    """A NaN or infinite value appeared in training; the last good checkpoint is kept."""


class StopSignals(list):
    """The stop signals received so far, in order (empty, so false, until one arrives), and
    ``previous``: the handler each replaced (:func:`catch_stop_signals` yields one).

    Examples:
        >>> received = StopSignals([signal.SIGUSR2])
        >>> received.previous = {signal.SIGUSR2: signal.SIG_DFL}
        >>> str(received.interrupted("in epoch 2 after cycle 3"))
        'interrupted by SIGUSR2 in epoch 2 after cycle 3'
    """

    previous: dict

    def interrupted(self, where: str) -> Interrupted:
        """The :class:`Interrupted` of the first signal received (``where``: the job's position)."""
        signum = self[0]
        return Interrupted(f"interrupted by {signal.Signals(signum).name} {where}", signum, self.previous.get(signum))


@contextmanager
def catch_stop_signals(enabled: bool = True):
    """Within the block, each of :data:`STOP_SIGNALS` appends its number to the yielded
    :class:`StopSignals` instead of acting (SIGINT raising ``KeyboardInterrupt``, SIGTERM ending the
    process), so a trainer can stop at a clean point (after a batch) with a checkpoint. The
    handlers are restored on leaving. Off the main thread (no signal handling there) it stays empty.

    Examples:
        >>> import os
        >>> before = signal.getsignal(signal.SIGTERM)
        >>> with catch_stop_signals() as received:
        ...     os.kill(os.getpid(), signal.SIGTERM)  # the process goes on
        ...     time.sleep(0.01)
        >>> [signal.Signals(s).name for s in received], signal.getsignal(signal.SIGTERM) is before
        (['SIGTERM'], True)
    """
    received = StopSignals()
    received.previous = {}
    if enabled:
        try:
            for sig in STOP_SIGNALS:
                received.previous[sig] = signal.signal(sig, lambda signum, _: received.append(signum))
        except ValueError:  # not the main thread
            for sig, handler in received.previous.items():
                signal.signal(sig, handler)
            received.previous = {}
    try:
        yield received
    finally:
        for sig, handler in received.previous.items():
            signal.signal(sig, handler)


catch_sigint = catch_stop_signals  # its name while it caught SIGINT alone


def env_generators(env) -> dict[str, torch.Generator]:
    """The ``torch.Generator`` attributes of an env (its own RNG streams), by name."""
    return {k: v for k, v in vars(env).items() if isinstance(v, torch.Generator)}


class Checkpointer:
    """Writes ``<job>/ckpt/last.pt`` atomically every ``interval_s`` seconds (and on demand).

    A write goes to a temporary file that is renamed over the last one, so a job killed at any
    moment leaves the previous complete checkpoint in place.

    Examples:
        >>> import tempfile
        >>> c = Checkpointer(tempfile.mkdtemp(), interval_s=0.0)
        >>> c.save({"x": torch.ones(2)}); c.load()["x"].tolist()
        [1.0, 1.0]
    """

    def __init__(self, job_dir: str | Path, interval_s: float):
        if interval_s < 0:
            raise ValueError(f"checkpoint interval {interval_s} s must be >= 0")
        self.dir = Path(job_dir) / "ckpt"
        self.path = self.dir / "last.pt"
        self.interval_s = float(interval_s)
        self._last = time.monotonic()

    def due(self) -> bool:
        return time.monotonic() - self._last >= self.interval_s

    def save(self, state: dict) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(".tmp")
        torch.save(state, tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, self.path)
        self._last = time.monotonic()

    def exists(self) -> bool:
        return self.path.is_file()

    def load(self) -> dict:
        if not self.exists():
            raise ValueError(f"{self.dir.parent}: no checkpoint at {self.path}")
        return torch.load(self.path, weights_only=False)
