"""Exploring rollouts for a policy snapshot, in the learner's process or beside it.

The off-policy trainer's ``agent.rollouts``:

- ``sync`` (Baselines): a cycle's rollouts use the policy its previous cycle's gradient steps
  left; rollouts and gradient steps take turns on one core.
- ``lagged``: the rollouts of cycle ``c + 1`` use the policy as it was *before* cycle ``c``'s
  gradient steps (the actor weights one cycle of gradient steps behind; the normaliser's
  statistics current: they include cycle ``c``'s rollouts). Run in the learner's process, after
  the gradient steps: the reference of ``async``.
- ``async``: the same rollouts, bit for bit, collected by a child process while the learner
  runs cycle ``c``'s gradient steps, so the simulation runs beside the update on a second core.

What makes the two executors give the same data is that the actor is stateless: a
:class:`RolloutRequest` carries everything a batch of rollouts depends on (the exploring
policy's state dict, the learned potential's state, the env seeds' counters and the state of
the actor's own torch random stream, which draws the exploration noise), and a
:class:`RolloutResult` returns the rollouts with the potential and the random stream as they
ended. The trainer keeps the request in flight in its checkpoint and sends it again on resume.

Examples:
    >>> import torch
    >>> state = actor_rng_state(seed=0)
    >>> torch.equal(state, actor_rng_state(seed=0)), torch.equal(state, actor_rng_state(seed=1))
    (True, False)
"""
from __future__ import annotations

import multiprocessing
import signal
import time
import traceback
from dataclasses import dataclass

import numpy as np
import torch
from tensordict import TensorDictBase

__all__ = ["ROLLOUT_MODES", "InlineRollouts", "ProcessRollouts", "RolloutActor", "RolloutRequest", "RolloutResult",
           "actor_rng_state", "rollout_seed"]

#: ``agent.rollouts``.
ROLLOUT_MODES = ("sync", "lagged", "async")


def rollout_seed(base: int, counter: int, test: bool = False) -> int:
    """The env seed of rollout batch ``counter`` of a job seeded ``base`` (test batches: their own stream)."""
    seq = np.random.SeedSequence([int(base), int(test), int(counter)])
    return int(seq.generate_state(1)[0] % 2**31)


def actor_rng_state(seed: int) -> torch.Tensor:
    """The initial state of the actor's torch random stream of a job seeded ``seed`` (``lagged``/``async``):
    its own stream, so that the learner's draws (replay samples) and the actor's (exploration noise) do
    not depend on which runs first."""
    seq = np.random.SeedSequence([int(seed), 0x5EED])  # a stream apart from the learner's torch.manual_seed(seed)
    return torch.Generator().manual_seed(int(seq.generate_state(1)[0])).get_state()


@dataclass
class RolloutRequest:
    """Everything a batch of exploring rollouts depends on.

    Attributes:
        explore: the exploring policy's ``state_dict`` (normaliser, actor, noise modules), cloned.
        potential: the learned potential's buffers and update count (None: a stationary potential).
        counters: one entry per rollout batch: the env reseed counter (None: the env is not reseeded).
        rng: the actor's torch random state before these rollouts.

    Examples:
        >>> request = RolloutRequest({}, None, [0, 1], actor_rng_state(seed=3))
        >>> RolloutRequest(**vars(request)).counters  # how a checkpoint keeps it: a plain dict
        [0, 1]
    """

    explore: dict
    potential: dict | None
    counters: list
    rng: torch.Tensor


@dataclass
class RolloutResult:
    """The rollouts of a :class:`RolloutRequest` (``[envs, steps]`` batches, in order), the learned
    potential after them (None: stationary), the actor's random state after them and the seconds
    the actor took to collect them.

    Examples:
        >>> result = RolloutResult([], None, actor_rng_state(seed=0))
        >>> result.batches, result.seconds
        ([], 0.0)
    """

    batches: list
    potential: dict | None
    rng: torch.Tensor
    seconds: float = 0.0


def potential_snapshot(potential) -> dict | None:
    """A learned potential's buffers and update count (None: none)."""
    if potential is None:
        return None
    return {"buffers": {k: v.clone() for k, v in potential.named_buffers()}, "updates": int(potential.updates)}


def load_potential(potential, snapshot: dict | None) -> None:
    """Sets a learned potential to a :func:`potential_snapshot`."""
    if potential is None or snapshot is None:
        return
    for k, v in snapshot["buffers"].items():
        setattr(potential, k, v.clone())
    potential.updates = snapshot["updates"]


class RolloutActor:
    """Runs a :class:`RolloutRequest` on an env and an exploring policy with a collector over them.

    Args:
        env: the trainer's batched env (reseeded with :func:`rollout_seed` where ``reseed`` is set).
        explore: the exploring policy the collector runs (loaded with each request's state dict).
        batches: the collector's iterator (one ``[envs, steps]`` batch of whole episodes per ``next``).
        potential: the env's learned potential, or None.
        reseed: the base of the env seeds, or None.
        restore: put the policy and the torch random state back after a request (the learner's own
            process, where they are the learner's).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tensordict.nn import TensorDictModule
        >>> class Env:  # a stand-in: an env that is never reseeded needs only to be there
        ...     pass
        >>> policy = TensorDictModule(torch.nn.Linear(1, 1), in_keys=["x"], out_keys=["y"])
        >>> batches = iter([TensorDict({"x": torch.rand(2, 3, 1)}, [2, 3])])
        >>> actor = RolloutActor(Env(), policy, batches, potential=None, reseed=None)
        >>> request = RolloutRequest(policy.state_dict(), None, [None], actor_rng_state(0))
        >>> result = actor.run(request)
        >>> len(result.batches), result.batches[0].batch_size
        (1, torch.Size([2, 3]))
    """

    def __init__(self, env, explore, batches, potential=None, reseed: int | None = None, restore: bool = True):
        self.env, self.explore, self.batches = env, explore, batches
        self.potential, self.reseed, self.restore = potential, reseed, restore

    @torch.no_grad()
    def run(self, request: RolloutRequest) -> RolloutResult:
        t = time.perf_counter()
        own_rng = torch.get_rng_state()
        own_policy = {k: v.clone() for k, v in self.explore.state_dict().items()} if self.restore else None
        try:
            self.explore.load_state_dict(request.explore)
            load_potential(self.potential, request.potential)
            torch.set_rng_state(request.rng)
            out = []
            for counter in request.counters:
                if counter is not None and self.reseed is not None:
                    self.env.set_seed(rollout_seed(self.reseed, counter))
                data: TensorDictBase = next(self.batches)  # a new tensordict per batch (the collector's default)
                out.append(data)
            return RolloutResult(out, potential_snapshot(self.potential), torch.get_rng_state(),
                                 time.perf_counter() - t)
        finally:
            if self.restore:
                torch.set_rng_state(own_rng)
                self.explore.load_state_dict(own_policy)


class InlineRollouts:
    """``agent.rollouts=lagged``: a request runs in this process when its result is asked for (after the
    learner's gradient steps, so nothing the learner reads changes under it).

    Examples:
        >>> from tensordict import TensorDict
        >>> from tensordict.nn import TensorDictModule
        >>> policy = TensorDictModule(torch.nn.Linear(1, 1), in_keys=["x"], out_keys=["y"])
        >>> batches = iter([TensorDict({"x": torch.rand(2, 3, 1)}, [2, 3])])
        >>> rollouts = InlineRollouts(RolloutActor(None, policy, batches))
        >>> rollouts.submit(RolloutRequest(policy.state_dict(), None, [None], actor_rng_state(0)))
        >>> len(rollouts.result().batches)
        1
    """

    startup_s = 0.0  # nothing to start

    def __init__(self, actor: RolloutActor):
        self.actor, self._pending = actor, None

    def submit(self, request: RolloutRequest) -> None:
        self._pending = request

    def result(self) -> RolloutResult:
        request, self._pending = self._pending, None
        if request is None:
            raise RuntimeError("no rollout request in flight")
        return self.actor.run(request)

    def close(self) -> None:
        self._pending = None


def _serve(conn, config: dict, threads: int) -> None:
    """The child of :class:`ProcessRollouts`: builds the job's env and policy from its config, then
    answers requests until it is sent None (or its parent goes away)."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGUSR2):  # the parent stops the job and then this child
        signal.signal(sig, signal.SIG_IGN)
    try:
        from omegaconf import OmegaConf
        from torchrl.collectors import Collector

        from srs_torchrl.training.domains.fetch.build import build_fetch_experiment

        torch.set_num_threads(threads)
        cfg = OmegaConf.create(config)
        torch.manual_seed(int(cfg.seed))
        x = build_fetch_experiment(cfg)
        collector = Collector(x.env, x.explore, frames_per_batch=x.env.batch_size.numel() * x.max_steps,
                              total_frames=-1, reset_at_each_iter=True)
        potential = x.shaping.potential if x.shaping is not None and not x.shaping.potential.stationary else None
        actor = RolloutActor(x.env, x.explore, iter(collector), potential, x.reseed, restore=False)
        conn.send(("ready", None))
    except BaseException:  # noqa: BLE001 - the parent raises it
        conn.send(("error", traceback.format_exc()))
        return
    while True:
        try:
            request = conn.recv()
        except EOFError:
            break
        if request is None:
            break
        try:
            conn.send(("ok", actor.run(request)))
        except BaseException:  # noqa: BLE001
            conn.send(("error", traceback.format_exc()))
    collector.shutdown()


class ProcessRollouts:
    """``agent.rollouts=async``: requests run in a child process (started with ``spawn``) that builds
    its own copy of the job's env and policy from the job's resolved config, so that the rollouts of
    the next cycle run while the learner takes this cycle's gradient steps.

    Args:
        config: the job's config as a plain container (``OmegaConf.to_container(cfg, resolve=True)``).
        threads: torch threads of the child (the learner's count).

    Example (what ``OffPolicyTrainer`` does with ``agent.rollouts=async``; ``tests/test_rollouts_async.py``)::

        rollouts = ProcessRollouts(OmegaConf.to_container(cfg, resolve=True))
        rollouts.submit(request)   # returns at once; the child collects
        ...                        # the learner's gradient steps
        result = rollouts.result()
        rollouts.close()
    """

    def __init__(self, config: dict, threads: int = 1):
        ctx = multiprocessing.get_context("spawn")
        self._conn, child = ctx.Pipe()
        # not a daemon: env.parallel=true gives the child env processes of its own; if this process dies,
        # the child reads the end of the pipe and exits
        self._proc = ctx.Process(target=_serve, args=(child, config, threads), name="srs-rollouts")
        self._proc.start()
        child.close()
        self._ready, self._in_flight = False, False
        self.startup_s = 0.0  # how long the first result waited for the child to be built

    def _receive(self):
        try:
            kind, payload = self._conn.recv()
        except EOFError:
            raise RuntimeError(f"the rollout process died (exit code {self._proc.exitcode})") from None
        if kind == "error":
            raise RuntimeError(f"the rollout process failed:\n{payload}")
        return payload

    def submit(self, request: RolloutRequest) -> None:
        if self._in_flight:
            raise RuntimeError("a rollout request is already in flight")
        self._conn.send(request)  # queued in the pipe while the child still builds
        self._in_flight = True

    def result(self) -> RolloutResult:
        if not self._in_flight:
            raise RuntimeError("no rollout request in flight")
        if not self._ready:
            t = time.perf_counter()
            self._receive()  # "ready"
            self._ready = True
            self.startup_s = time.perf_counter() - t
        self._in_flight = False
        return self._receive()

    def close(self) -> None:
        if self._proc.is_alive():
            try:
                # a request in flight (a stopped job): take its answer, so that the child is not left
                # blocked sending it and reads the stop
                while self._in_flight and self._conn.poll(60):
                    kind, _ = self._conn.recv()
                    self._in_flight = kind == "ready"
                self._conn.send(None)
            except (BrokenPipeError, EOFError, OSError):
                pass
            self._proc.join(timeout=30)
            if self._proc.is_alive():
                self._proc.terminate()
                self._proc.join(timeout=5)
        self._conn.close()
