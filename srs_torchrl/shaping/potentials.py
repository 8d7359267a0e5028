"""Potentials over the subgoal history: the counter (SRS) and the naive one (NRS)."""
from __future__ import annotations

import math

import torch
from torch import nn

__all__ = ["Potential", "CounterPotential", "NaivePotential", "make_potential"]


class Potential(nn.Module):
    """Base class. ``forward(count, node, on_subgoal) -> phi``, all ``[..., 1]``.

    ``count`` is the number of subgoals achieved in order so far, ``node`` the abstract state
    (last subgoal achieved, 0 for none), ``on_subgoal`` whether the current state achieves any
    subgoal of the series (order ignored).
    """

    def __init__(self, eta: float):
        super().__init__()
        if not math.isfinite(eta) or eta < 0:
            raise ValueError(f"eta={eta} must be finite and >= 0")
        self.eta = float(eta)


class CounterPotential(Potential):
    """SRS: ``Phi(h) = eta * c(h)``, ``c`` = subgoals achieved in order (depth in a DAG).

    Examples:
        >>> CounterPotential(0.5)(torch.tensor([[2]]), torch.tensor([[2]]), torch.tensor([[False]]))
        tensor([[1.]])
    """

    def forward(self, count, node, on_subgoal):
        return self.eta * count.to(torch.float32)


class NaivePotential(Potential):
    """NRS: ``Phi(s) = eta`` if ``s`` is a subgoal state, else 0 (the paper's naive shaping).

    Markovian in the state, so the bonus is paid on the step a subgoal is entered and taken
    back on the step it is left.

    Examples:
        >>> NaivePotential(0.5)(torch.tensor([[0]]), torch.tensor([[0]]), torch.tensor([[True]]))
        tensor([[0.5000]])
    """

    def forward(self, count, node, on_subgoal):
        return self.eta * on_subgoal.to(torch.float32)


def make_potential(kind: str, eta: float) -> Potential:
    """Builds a potential from its config name: ``counter`` or ``naive``."""
    if kind == "counter":
        return CounterPotential(eta)
    if kind == "naive":
        return NaivePotential(eta)
    raise ValueError(f"potential={kind!r}: expected one of 'counter', 'naive'")
