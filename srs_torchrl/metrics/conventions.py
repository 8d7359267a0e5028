"""Scoring conventions: our rule for time to threshold and asymptotic performance, and the authors'.

The paper states its measures in words; the authors' analysis scripts
(``takato86/analyze_result``: ``pinball/analyze.py`` and ``fourrooms/analyze.py``) read them
differently from ours in a few details. A :class:`ScoringRule` holds every such detail, so that a
job can be scored both ways from the same episode lengths (``env.metrics.convention`` picks the
headline one; ``summary.json`` and the report carry the other beside it).

Pinball, the authors' rule (``pinball/analyze.py`` at 4fbe924, the version with the paper's
thresholds 3000/2000/1000/500): ``rolling(window=10, min_periods=5).mean()`` (episodes 5-9 are
averaged over the episodes so far), the first crossing ``<= threshold`` is searched from episode 6
on, and the time is that episode minus 5 (``enumerate(v_list[5:])``, ``step + 1``); a run that
never crosses counts as 250 (``len(v_list)``). The asymptote is episode 250 alone
(``n_window=1, episode=250``; an earlier version, with thresholds 4000/3000/2000/1000, used the
mean of episodes 191-200). Ours: a full 10-episode window, time = the crossing episode, asymptote
= mean of episodes 201-250.

Four-rooms, the authors' rule (``fourrooms/analyze.py``): their runner records the 0-based index
of an episode's last step (moves - 1, ``fourroom/__main__.py``), the time is the first episode with
a recorded value ``< threshold`` (the same episodes as our ``moves <= threshold``), and the
asymptote is the mean recorded value of the last 10 episodes (991-1000). Ours: moves, the last 100
episodes.

Example:
    >>> import torch
    >>> rule = SCORING_RULES["pinball"]["authors"]
    >>> steps = torch.tensor([[10000.0] * 5 + [100.0] * 5])
    >>> goal = torch.ones_like(steps, dtype=torch.bool)
    >>> rule.time_to_threshold(steps, goal, [6000, 5100, 100])  # ep. 9: 50400 / 9 = 5600; ep. 10: 5050
    tensor([[4., 5., nan]], dtype=torch.float64)
    >>> scoring_rule("pinball", {"smoothing": 10, "asymptotic_window": 50}).time_to_threshold(steps, goal, [6000])
    tensor([[10.]], dtype=torch.float64)
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import torch

from srs_torchrl.metrics.performance import moving_average
from srs_torchrl.metrics.performance import time_to_threshold as _ours_time_to_threshold

__all__ = ["CONVENTIONS", "SCORING_RULES", "ScoringRule", "scoring_rule"]

#: The conventions a job can be scored under.
CONVENTIONS = ("ours", "authors")


@dataclass(frozen=True)
class ScoringRule:
    """How episode lengths become a time to threshold and an asymptotic performance.

    Attributes:
        name: ``ours`` | ``authors``.
        smoothing: trailing moving-average window (episodes).
        min_periods: episodes a window needs before its average counts (``smoothing`` = a full window).
        first_episode: the first episode (1-based) whose average may cross.
        time_origin: subtracted from the crossing episode to give the time.
        step_offset: added to every episode length before scoring (the authors' four-rooms runner
            records moves - 1).
        strict: cross at ``< threshold`` instead of ``<= threshold``.
        asymptotic_episodes: ``(first, last)`` episodes, 1-based inclusive, whose mean is the
            asymptote; negative values count from the end (``(-50, -1)``: the last 50).
        require_goal: the crossing episode must have reached the goal (``None``: only without smoothing).
        source: where the rule comes from, for the report.

    Example:
        >>> r = ScoringRule("ours", smoothing=1, asymptotic_episodes=(-2, -1))
        >>> r.asymptotic(torch.tensor([[100.0, 20.0, 18.0]]))
        tensor([19.], dtype=torch.float64)
    """

    name: str
    smoothing: int = 1
    min_periods: int | None = None
    first_episode: int = 1
    time_origin: int = 0
    step_offset: float = 0.0
    strict: bool = False
    asymptotic_episodes: tuple[int, int] = (-100, -1)
    require_goal: bool | None = None
    source: str = ""

    def describe(self, episodes: int) -> str:
        """One line for the report: the rule in words."""
        a, b = self._window(episodes)
        partial = self.min_periods not in (None, self.smoothing)
        parts = [f"{self.smoothing}-episode moving average" + (
            f" (from {self.min_periods} episodes)" if partial else " (full windows only)")
            if self.smoothing > 1 else "no smoothing",
            f"first crossing {'<' if self.strict else '<='} threshold"
            + (f" from episode {self.first_episode}" if self.first_episode > 1 else ""),
            f"time = episode - {self.time_origin}" if self.time_origin else "time = episode",
            f"asymptote = mean of episodes {a}-{b}" if a != b else f"asymptote = episode {a}"]
        if self.step_offset:
            parts.insert(0, f"lengths {self.step_offset:+g}")
        return "; ".join(parts) + (f" ({self.source})" if self.source else "")

    def _window(self, episodes: int) -> tuple[int, int]:
        a, b = (e if e > 0 else episodes + 1 + e for e in self.asymptotic_episodes)
        a, b = max(1, min(a, episodes)), max(1, min(b, episodes))  # a tiny test budget: what there is
        return min(a, b), b

    def _lengths(self, steps: torch.Tensor) -> torch.Tensor:
        return steps.double() + self.step_offset

    def time_to_threshold(self, steps: torch.Tensor, reached_goal: torch.Tensor | None,
                          thresholds: Sequence[float]) -> torch.Tensor:
        """``[runs, len(thresholds)]`` times (NaN: never), from ``[runs, episodes]`` lengths."""
        x = self._lengths(steps)
        plain = (self.min_periods in (None, self.smoothing) and self.first_episode == 1 and not self.strict
                 and not self.time_origin)
        if plain:  # our rule: one implementation, shared with the job summary
            return _ours_time_to_threshold(x, thresholds, self.smoothing, reached_goal, self.require_goal)
        avg = moving_average(x, self.smoothing, self.min_periods)
        require = (self.smoothing == 1) if self.require_goal is None else self.require_goal
        out = torch.full((x.shape[0], len(thresholds)), math.nan, dtype=torch.float64)
        for j, thr in enumerate(thresholds):
            hit = (avg < thr) if self.strict else (avg <= thr)
            hit[..., : self.first_episode - 1] = False
            if require and reached_goal is not None:
                hit &= reached_goal.bool()
            first = hit.double().argmax(-1) + 1 - self.time_origin
            out[:, j] = torch.where(hit.any(-1), first, torch.tensor(math.nan, dtype=torch.float64))
        return out

    def asymptotic(self, steps: torch.Tensor) -> torch.Tensor:
        """``[runs]``: the mean length over the asymptote's episodes."""
        a, b = self._window(steps.shape[-1])
        return self._lengths(steps)[..., a - 1: b].mean(-1)

    def window_label(self, episodes: int) -> str:
        a, b = self._window(episodes)
        return f"episodes {a}-{b}" if a != b else f"episode {a}"


#: The authors' rules, per domain (our rule is built from the job's ``env.metrics``).
SCORING_RULES: dict[str, dict[str, ScoringRule]] = {
    "pinball": {"authors": ScoringRule(
        "authors", smoothing=10, min_periods=5, first_episode=6, time_origin=5, asymptotic_episodes=(250, 250),
        require_goal=False, source="takato86/analyze_result pinball/analyze.py")},
    "fourrooms": {"authors": ScoringRule(
        "authors", smoothing=1, first_episode=1, step_offset=-1.0, strict=True, asymptotic_episodes=(-10, -1),
        require_goal=False, source="takato86/analyze_result fourrooms/analyze.py")},
}


def scoring_rule(env: str, metrics: Mapping, convention: str | None = None) -> ScoringRule:
    """The rule a domain's job is scored by: ``ours`` from its ``env.metrics``, or the authors'.

    ``convention`` defaults to ``metrics["convention"]`` (``ours`` where a job predates the key).

    Example:
        >>> scoring_rule("pinball", {"smoothing": 10, "asymptotic_window": 50}).asymptotic_episodes
        (-50, -1)
        >>> scoring_rule("pinball", {"smoothing": 10, "asymptotic_window": 50}, "authors").time_origin
        5
    """
    convention = convention or metrics.get("convention", "ours") or "ours"
    if convention == "ours":
        return ScoringRule("ours", smoothing=int(metrics["smoothing"]),
                           asymptotic_episodes=(-int(metrics["asymptotic_window"]), -1))
    known = SCORING_RULES.get(env, {})
    if convention not in known:
        have = ["ours", *known]
        raise ValueError(f"env.metrics.convention={convention!r}: {env} is scored under {have}; "
                         f"expected one of them")
    return known[convention]
