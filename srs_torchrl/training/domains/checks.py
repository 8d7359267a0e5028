"""What every domain's spec shares: its common fields and the value checks (one rule each)."""
from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["EpisodeSpec", "ShapingSpec", "episode_fields", "finite_rate", "shaping_spec"]


@dataclass(frozen=True)
class ShapingSpec:
    """The shaping's numbers (``SubgoalShaping`` is built from them, the kernels read them here).

    Examples:
        >>> ShapingSpec("naive", "authors", eta=1.0, gamma=0.99, terminal_potential="zero", achiever="exact").kind
        2
    """

    potential: str  # counter | naive | learned
    variant: str  # naive: paper | authors | entry_bonus
    eta: float
    gamma: float
    terminal_potential: str  # zero | authors
    achiever: str  # exact | radius | box

    @property
    def kind(self) -> int | None:
        """The fixed potential's code for the numba kernels (``shaping.potentials.POTENTIAL_KINDS``;
        None: the learned potential or the non-potential entry bonus, which they refuse)."""
        from srs_torchrl.shaping.potential_factory import fixed_potential_class
        from srs_torchrl.shaping.potentials import POTENTIAL_KINDS

        cls = fixed_potential_class(self.potential, self.variant)
        return None if cls is None else POTENTIAL_KINDS.get(cls.__name__)


def shaping_spec(cfg, achiever: str | None = None) -> ShapingSpec | None:
    """The shaping's spec of a config (None: no shaping); ``achiever``: the domain's own where its
    env config names none (Fetch: ``box``)."""
    sh = cfg.shaping
    if sh.potential == "none":
        return None
    return ShapingSpec(potential=str(sh.potential), variant=str(sh.variant), eta=finite_rate("shaping.eta", sh.eta),
                       gamma=finite_rate("agent.gamma", cfg.agent.gamma), terminal_potential=str(sh.terminal_potential),
                       achiever=str(cfg.env.achiever.kind) if achiever is None else achiever)


@dataclass(frozen=True)
class EpisodeSpec:
    """The fields of every episode-budget spec (a domain's spec adds its learner's and env's)."""

    n_envs: int  # runs x series: one env per independent run
    episodes: int
    max_steps: int | None  # the time limit (a truncation)
    gamma: float
    lr: float  # agent.lr (pinball: the actor's and the critic's unless they are given)
    init: float  # the learner's initial weights
    device: str
    shaping: ShapingSpec | None  # None: the base learner


def finite_rate(key: str, value) -> float:
    """``value`` as a float, or a ``ValueError`` naming ``key``: a step size, a discount or an
    eta must be a finite number >= 0."""
    v = float(value)
    if not math.isfinite(v) or v < 0:
        raise ValueError(f"{key}={value}: expected a finite number >= 0")
    return v


def episode_fields(cfg, n_envs: int) -> dict:
    """The :class:`EpisodeSpec` fields of a config (``n_envs``: its envs, one per independent run)."""
    return dict(n_envs=n_envs, episodes=int(cfg.episodes) if cfg.episodes is not None else 0,
                max_steps=cfg.env.max_steps, gamma=finite_rate("agent.gamma", cfg.agent.gamma),
                lr=finite_rate("agent.lr", cfg.agent.lr), init=float(cfg.agent.init), device=str(cfg.device),
                shaping=shaping_spec(cfg))
