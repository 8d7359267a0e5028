"""The one loop every engine runs in: checkpoints, Ctrl-C, the NaN stop and the progress bar.

An engine (on-policy: :class:`~srs_torchrl.training.engines.base.OnPolicyEngine`; off-policy:
:class:`~srs_torchrl.training.offpolicy.OffPolicyTrainer`) implements :class:`LoopSteps`: it
opens its state (or restores a checkpoint), advances one unit at a time (a batched step or a
block of them; a cycle or an epoch's end) and says where it may be checkpointed. The loop
checkpoints every ``checkpointer.interval_s`` seconds and on a stop signal (SIGINT, SIGTERM,
SIGUSR2: ``checkpoint.STOP_SIGNALS``; then raises :class:`Interrupted`), and on a
:class:`NonFiniteError` says what is left: the last checkpoint, written before the bad value. The
learned potential is saved and restored here too.
"""
from __future__ import annotations

from abc import ABC, abstractmethod

from srs_torchrl.training.checkpoint import Checkpointer, NonFiniteError, catch_stop_signals

__all__ = ["LoopSteps", "potential_state", "restore_potential", "run_loop"]


class LoopSteps(ABC):
    """What :func:`run_loop` asks of an engine."""

    progress: bool = False
    bar = None  # the loop's tqdm bar while it runs (None without progress)

    @abstractmethod
    def loop_open(self, resume: dict | None) -> None:
        """Builds the loop state, or restores it from a loaded checkpoint."""

    @abstractmethod
    def loop_step(self) -> bool:
        """One unit of the job; True when the job is done."""

    def may_checkpoint(self) -> bool:
        """Whether a checkpoint may be taken now (between units)."""
        return True

    @abstractmethod
    def checkpoint_state(self) -> dict:
        """Everything that determines the rest of the job (checked finite where it must be)."""

    def after_checkpoint(self) -> None:
        """After a checkpoint is written (the off-policy trainer prunes its replay chunks)."""

    @abstractmethod
    def position(self) -> str:
        """Where the job is, for the Ctrl-C message ("after 1234 env steps")."""

    @abstractmethod
    def progress_bar(self) -> dict:
        """``tqdm`` arguments of the progress bar (total, initial, unit, desc)."""

    def loop_finish(self) -> None:
        """At the normal end of the job."""

    def loop_close(self) -> None:
        """Always, at the end (collectors shut down)."""


def run_loop(steps: LoopSteps, checkpointer: Checkpointer | None, resume: dict | None) -> None:
    """Runs ``steps`` to the end of its job (see the module docstring)."""
    steps.loop_open(resume)
    with catch_stop_signals(checkpointer is not None) as interrupted:
        if steps.progress:
            from tqdm.auto import tqdm

            steps.bar = tqdm(mininterval=2.0, **steps.progress_bar())
        try:
            while not steps.loop_step():
                if checkpointer is not None and steps.may_checkpoint() and (interrupted or checkpointer.due()):
                    checkpointer.save(steps.checkpoint_state())
                    steps.after_checkpoint()
                    if interrupted:
                        raise interrupted.interrupted(f"{steps.position()}; checkpoint in {checkpointer.path}")
            steps.loop_finish()
        except NonFiniteError as e:
            kept = checkpointer is not None and checkpointer.path.exists()
            raise NonFiniteError(f"{e}; " + (f"the last good checkpoint is kept ({checkpointer.path})" if kept
                                             else "no checkpoint had been written yet")) from None
        finally:
            steps.loop_close()
            if steps.bar is not None:
                steps.bar.close()
                steps.bar = None


def potential_state(potential) -> dict | None:
    """A learned potential's buffers (its values and open segments) for a checkpoint (None: none)."""
    return None if potential is None else {k: v.clone() for k, v in potential.named_buffers()}


def restore_potential(potential, state: dict | None) -> None:
    """Restores :func:`potential_state` (sized lazily: assigned, not copied)."""
    if potential is not None and state is not None:
        for k, v in state.items():
            setattr(potential, k, v.clone())
