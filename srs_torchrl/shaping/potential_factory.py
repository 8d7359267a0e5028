"""``make_potential``: a potential from its config name (counter, naive, learned)."""
from __future__ import annotations

from srs_torchrl.shaping.learned_potential import LearnedPotential
from srs_torchrl.shaping.potentials import (
    NAIVE_VARIANTS, CounterPotential, NaiveEntryBonus, NaivePotential, NaiveTransitionPotential, Potential,
)

__all__ = ["make_potential", "fixed_potential_class"]

#: The naive potential's classes by ``shaping.variant``.
NAIVE_CLASSES = {"paper": NaivePotential, "authors": NaiveTransitionPotential, "entry_bonus": NaiveEntryBonus}


def fixed_potential_class(kind: str, variant: str = "paper") -> type | None:
    """The class :func:`make_potential` builds for a fixed potential (``counter``, ``naive``), None
    for ``learned`` or ``none``: what a kernel that implements the fixed potentials looks up.

    Examples:
        >>> fixed_potential_class("naive", "authors").__name__, fixed_potential_class("learned")
        ('NaiveTransitionPotential', None)
    """
    if kind == "naive":
        return NAIVE_CLASSES[variant]
    return CounterPotential if kind == "counter" else None


def make_potential(kind: str, eta: float, num_subgoals: int | None = None, groups: int = 1, lr: float = 0.1,
                   init: float = 0.0, variant: str = "paper") -> Potential:
    """Builds a potential from its config name: ``counter``, ``naive`` or ``learned``.

    ``variant`` (``naive`` only, one of :data:`NAIVE_VARIANTS`): ``authors`` builds
    :class:`NaiveTransitionPotential`, ``entry_bonus`` the non-potential :class:`NaiveEntryBonus`.

    ``learned`` (:class:`~srs_torchrl.shaping.learned_potential.LearnedPotential`) needs
    ``num_subgoals`` (its table has ``num_subgoals + 1`` abstract states), ``groups`` (one
    table per independent run; envs map to groups run-major), its step size ``lr`` and ``init``.
    """
    if variant not in NAIVE_VARIANTS:
        raise ValueError(f"shaping.variant={variant!r}: expected one of {NAIVE_VARIANTS}")
    if kind == "naive":
        return NAIVE_CLASSES[variant](eta)
    if variant != "paper" and kind != "none":
        raise ValueError(f"shaping.variant={variant!r} applies to the naive potential (NRS) only, not {kind!r}")
    if kind == "counter":
        return CounterPotential(eta, num_subgoals=num_subgoals)
    if kind == "learned":
        if num_subgoals is None:
            raise ValueError("potential='learned' needs num_subgoals")
        return LearnedPotential(eta, num_subgoals + 1, groups=groups, lr=lr, init=init)
    raise ValueError(f"potential={kind!r}: expected one of 'counter', 'naive', 'learned'")
