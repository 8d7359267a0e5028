"""Potentials over the subgoal history: the counter (SRS) and the naive ones (NRS); the learned
one is in ``learned_potential``, and ``potential_factory.make_potential`` builds any of them from
its config name (so that this module and ``learned_potential`` do not import each other)."""
from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from srs_torchrl.jit import njit

__all__ = ["Potential", "CounterPotential", "NaivePotential", "NaiveTransitionPotential", "NaiveEntryBonus",
           "NAIVE_VARIANTS", "POTENTIAL_KINDS", "potential_one"]

#: ``paper``: NRS as the paper defines it, Phi(s) = eta on subgoal states. ``authors``: the
#: authors' ``shaper`` library (``NaiveSRS``), Phi = eta on the step a new subgoal is achieved.
#: ``entry_bonus``: NOT potential based, a bonus of eta on every entry into a subgoal state
#: (the hypothesis tested for the paper's NRS numbers, docs/results/fourrooms_nrs_entry_bonus).
NAIVE_VARIANTS = ("paper", "authors", "entry_bonus")


class Potential(nn.Module):
    """Base class. ``forward(count, node, on_subgoal, advanced=None) -> phi``, all ``[..., 1]``.

    ``count`` is the number of subgoals achieved in order so far (a subgoal achieved by the
    reset state counts at the reset), ``node`` the abstract state (a path: the last subgoal
    achieved, 0 for none; a partial order: the bitmask of the achieved set), ``on_subgoal``
    whether the current state achieves any subgoal of the series (order ignored), ``advanced``
    whether the step into this state (or, at a reset, the reset state) counted a new subgoal.
    """

    #: False for a potential that changes while the agent learns (the learned one): shaping
    #: stored in a replay buffer must then be recomputed from the stored abstract states.
    stationary = True
    #: False for a bonus that is not ``gamma * Phi(h') - Phi(h)`` (:meth:`bonus` gives it): no
    #: policy-invariance guarantee, and the fused engines refuse it (they apply the potential form).
    potential_based = True

    def bonus(self, phi: torch.Tensor, phi_next: torch.Tensor) -> torch.Tensor:
        """The shaping term of a step, for a potential that is not potential based."""
        raise NotImplementedError(f"{type(self).__name__} is potential based: the term is gamma * Phi' - Phi")

    def __init__(self, eta: float):
        super().__init__()
        if not math.isfinite(eta) or eta < 0:
            raise ValueError(f"eta={eta} must be finite and >= 0")
        self.eta = float(eta)

    def observe(self, reward, node, next_node, terminated, done, gamma: float) -> None:
        """Called by ``SubgoalShaping`` on every env step with the env's own reward (a learned
        potential updates itself here); a fixed potential ignores it."""

    def reset_segments(self, reset) -> None:
        """Called by ``SubgoalShaping`` on resets (``reset``: the ``[n]`` mask, None for all)."""

    def bounds(self, reward_range: tuple[float, float], gamma: float) -> tuple[float, float]:
        """``(min, max)`` of ``Phi`` (used to keep a learner's return clipping valid under shaping)."""
        raise NotImplementedError


class CounterPotential(Potential):
    """SRS: ``Phi(h) = eta * c(h)``, ``c`` = subgoals achieved in order (a partial order: the size of the achieved set).

    Examples:
        >>> CounterPotential(0.5)(torch.tensor([[2]]), torch.tensor([[2]]), torch.tensor([[False]]))
        tensor([[1.]])
    """

    def __init__(self, eta: float, num_subgoals: int | None = None):
        super().__init__(eta)
        self.num_subgoals = num_subgoals

    def forward(self, count, node, on_subgoal, advanced=None):
        return self.eta * count.to(torch.float32)

    def bounds(self, reward_range, gamma):
        if self.num_subgoals is None:
            raise ValueError("CounterPotential.bounds needs num_subgoals")
        return 0.0, self.eta * self.num_subgoals


class NaivePotential(Potential):
    """NRS: ``Phi(s) = eta`` if ``s`` is a subgoal state, else 0 (the paper's naive shaping).

    Markovian in the state, so the bonus is paid on the step a subgoal is entered and taken
    back on the step it is left.

    Examples:
        >>> NaivePotential(0.5)(torch.tensor([[0]]), torch.tensor([[0]]), torch.tensor([[True]]))
        tensor([[0.5000]])
    """

    def forward(self, count, node, on_subgoal, advanced=None):
        return self.eta * on_subgoal.to(torch.float32)

    def bounds(self, reward_range, gamma):
        return 0.0, self.eta


class NaiveTransitionPotential(Potential):
    """NRS as the authors' ``shaper`` library has it (``NaiveSRS``): ``Phi = eta`` on the step at
    which a new subgoal (in order) is achieved, 0 on every later step.

    Their potential is a function of the time since the last subgoal transition (eta when it
    is 0), not of the state: the bonus ``gamma * eta`` is paid on the step that achieves the
    subgoal and ``-eta`` is taken back on the next step, wherever the agent goes.
    ``shaping=nrs shaping.variant=authors``.

    Examples:
        >>> NaiveTransitionPotential(0.5)(torch.tensor([[1]]), torch.tensor([[1]]), torch.tensor([[True]]),
        ...                               torch.tensor([[True]]))
        tensor([[0.5000]])
    """

    def forward(self, count, node, on_subgoal, advanced=None):
        if advanced is None:
            raise ValueError("NaiveTransitionPotential needs `advanced` (did this step achieve a new subgoal)")
        return self.eta * advanced.to(torch.float32)

    def bounds(self, reward_range, gamma):
        return 0.0, self.eta


class NaiveEntryBonus(NaivePotential):
    """A NON-potential bonus: ``eta`` on every step that enters a subgoal state from a state that
    is none, nothing taken back when the agent leaves it.

    Not a shaping the paper proposes: the hypothesis for the paper's NRS numbers (a learner that
    loops through a subgoal state earns ``eta`` on every entry, and a loop of two steps can be
    worth more than the goal). Its "potential" is :class:`NaivePotential`'s ``eta * [on subgoal]``,
    kept as the transform's state, and the term is ``max(Phi(s') - Phi(s), 0)``, without gamma.
    ``shaping=nrs shaping.variant=entry_bonus``: the Collector engine and the fused torch kernel apply
    it; the numba kernels, which tabulate potentials, refuse it.

    Examples:
        >>> b = NaiveEntryBonus(0.5)
        >>> b.bonus(torch.tensor([0.0, 0.5, 0.5, 0.0]), torch.tensor([0.5, 0.0, 0.5, 0.0]))  # in, out, stay, none
        tensor([0.5000, 0.0000, 0.0000, 0.0000])
    """

    potential_based = False

    def bonus(self, phi, phi_next):
        return (phi_next - phi).clamp(min=0.0)


#: The fixed potentials' codes for :func:`potential_one`, by class name (NaiveEntryBonus has none:
#: it is not potential based, and the kernels that tabulate potentials refuse it).
POTENTIAL_KINDS = {"CounterPotential": 0, "NaivePotential": 1, "NaiveTransitionPotential": 2}


@njit
def potential_one(kind, eta, count, on_subgoal, advanced):  # pragma: no cover - compiled
    """``Phi`` of one run for a fixed potential (:data:`POTENTIAL_KINDS`): the numba twin of the
    ``forward`` of :class:`CounterPotential` (0), :class:`NaivePotential` (1) and
    :class:`NaiveTransitionPotential` (2), in float32."""
    f32 = np.float32
    if kind == 0:
        return f32(eta * f32(count))
    if kind == 1:
        return f32(eta * (f32(1.0) if on_subgoal else f32(0.0)))
    return f32(eta * (f32(1.0) if advanced else f32(0.0)))
