"""Where subgoal series come from: the paper's shipped data, user CSV files, a random generator."""
from __future__ import annotations

import csv
import math
from collections import defaultdict
from collections.abc import Callable, Sequence
from importlib import resources
from pathlib import Path

import torch

from srs_torchrl.shaping.series import SubgoalSeries

__all__ = ["read_subgoal_csv", "paper_subgoal_file", "random_points_series", "random_series", "reachable_states"]

#: The state columns of each domain's CSV schema (besides ``series`` and ``order``).
STATE_COLUMNS = {"fourrooms": ("state",), "pinball": ("x", "y")}


def paper_subgoal_file(domain: str, kind: str) -> Path:
    """Path of a shipped subgoal file: ``domain`` in fourrooms|pinball, ``kind`` human|random."""
    if domain not in STATE_COLUMNS:
        raise ValueError(f"domain={domain!r}: the paper's subgoal files exist for {sorted(STATE_COLUMNS)}")
    if kind not in ("human", "random"):
        raise ValueError(f"kind={kind!r}: expected 'human' or 'random'")
    return Path(str(resources.files("srs_torchrl") / "data" / domain / f"{kind}_subgoals.csv"))


def read_subgoal_csv(
    path: str | Path, state_columns: tuple[str, ...] | list[str], extra_columns: tuple[str, ...] = ()
) -> tuple[SubgoalSeries, dict[str, torch.Tensor]]:
    """Reads a subgoal file in the shipped CSV schema.

    One row per subgoal: ``series`` (an integer label), ``order`` (1, 2, ... within the series)
    and the state columns (four-rooms: ``state``; pinball: ``x``, ``y``). ``extra_columns``
    (e.g. ``radius``) are returned as ``[N, K]`` tensors.

    Examples:
        >>> series, _ = read_subgoal_csv(paper_subgoal_file("fourrooms", "human"), ["state"])
        >>> series.num_series, series.num_subgoals
        (10, 2)
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"subgoal file {str(path)!r} does not exist")
    needed = ["series", "order", *state_columns, *extra_columns]
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames or []
        missing = [c for c in needed if c not in header]
        if missing:
            raise ValueError(
                f"{path}: missing column(s) {missing}; expected a header with {needed}, got {header}"
            )
        rows: dict[int, list[tuple[int, list[float], list[float]]]] = defaultdict(list)
        for line_no, row in enumerate(reader, start=2):
            try:
                label = int(row["series"])
                order = int(row["order"])
                state = [float(row[c]) for c in state_columns]
                extra = [float(row[c]) for c in extra_columns]
            except (TypeError, ValueError):
                raise ValueError(
                    f"{path}, line {line_no}: values do not parse: {dict(row)}; expected integer series and "
                    f"order and numbers in {list(state_columns) + list(extra_columns)}"
                ) from None
            if not all(math.isfinite(v) for v in state + extra):
                raise ValueError(f"{path}, line {line_no}: non-finite value in {dict(row)}")
            rows[label].append((order, state, extra))
    if not rows:
        raise ValueError(f"{path}: no subgoal rows (the subgoal series is empty)")
    labels, series, extras = [], [], []
    for label in rows:  # file order of first appearance
        items = sorted(rows[label], key=lambda t: t[0])
        orders = [o for o, _, _ in items]
        if orders != list(range(1, len(items) + 1)):
            raise ValueError(f"{path}: series {label} has orders {orders}; expected 1..{len(items)} once each")
        labels.append(label)
        series.append([s for _, s, _ in items])
        extras.append([e for _, _, e in items])
    out = SubgoalSeries.ordered(series, labels=labels)
    k = out.num_subgoals
    extra_t = {}
    for j, name in enumerate(extra_columns):
        t = torch.full((len(series), k), float("nan"))
        for n, e in enumerate(extras):
            t[n, : len(e)] = torch.tensor([v[j] for v in e])
        extra_t[name] = t
    return out, extra_t


def reachable_states(table: torch.Tensor, start: int) -> torch.Tensor:
    """State ids reachable from ``start`` in a deterministic next-state table ``[S, A]``."""
    seen = torch.zeros(table.shape[0], dtype=torch.bool)
    seen[start] = True
    frontier = torch.tensor([start])
    while frontier.numel():
        nxt = table[frontier].flatten().unique()
        nxt = nxt[~seen[nxt]]
        seen[nxt] = True
        frontier = nxt
    return torch.nonzero(seen).flatten()


def random_series(
    candidates: torch.Tensor, n_series: int, length: int, seed: int, labels: list[int] | None = None
) -> SubgoalSeries:
    """``n_series`` random ordered series of ``length`` distinct states drawn from ``candidates``.

    ``candidates`` is ``[M]`` (state ids) or ``[M, d]`` (points). The draw uses its own seeded
    generator, so the same seed gives the same series.

    Examples:
        >>> s = random_series(torch.arange(10, 20), n_series=3, length=2, seed=0)
        >>> s.centres.shape
        torch.Size([3, 2, 1])
    """
    cands = candidates.reshape(candidates.shape[0], -1).to(torch.float64)
    if length < 1 or n_series < 1:
        raise ValueError(f"need n_series >= 1 and length >= 1, got {n_series} and {length}")
    if cands.shape[0] < length:
        raise ValueError(f"only {cands.shape[0]} candidate states for series of length {length}")
    g = torch.Generator().manual_seed(int(seed))
    picks = [cands[torch.randperm(cands.shape[0], generator=g)[:length]] for _ in range(n_series)]
    return SubgoalSeries.ordered([p.tolist() for p in picks], labels=labels)


def random_points_series(
    is_free: Callable[[torch.Tensor], torch.Tensor], n_series: int, length: int, seed: int,
    low: Sequence[float] = (0.0, 0.0), high: Sequence[float] = (1.0, 1.0), labels: list[int] | None = None,
    max_draws: int = 1_000_000,
) -> SubgoalSeries:
    """``n_series`` random ordered series of ``length`` points, uniform over the free part of a box.

    Points are drawn uniformly in ``[low, high]`` and kept where ``is_free(points [M, d]) -> [M]``
    is True (rejection sampling), with a seeded generator of its own: the same seed gives the
    same series. For pinball, ``is_free`` is ``PinballMap.is_free`` with a margin.

    Examples:
        >>> disc = lambda xy: ((xy - 0.5) ** 2).sum(-1) < 0.25 ** 2
        >>> s = random_points_series(disc, n_series=3, length=2, seed=0)
        >>> s.centres.shape, bool(disc(s.centres.reshape(-1, 2).double()).all())
        (torch.Size([3, 2, 2]), True)
    """
    if length < 1 or n_series < 1:
        raise ValueError(f"need n_series >= 1 and length >= 1, got {n_series} and {length}")
    lo = torch.as_tensor(low, dtype=torch.float64)
    hi = torch.as_tensor(high, dtype=torch.float64)
    g = torch.Generator().manual_seed(int(seed))
    need, kept, drawn = n_series * length, [], 0
    while sum(k.shape[0] for k in kept) < need:
        if drawn >= max_draws:
            raise ValueError(f"found only {sum(k.shape[0] for k in kept)} free points in {drawn} uniform draws "
                             f"(needed {need}): is there any free space?")
        batch = max(4 * need, 1024)
        pts = lo + (hi - lo) * torch.rand(batch, lo.numel(), generator=g, dtype=torch.float64)
        kept.append(pts[is_free(pts)])
        drawn += batch
    pts = torch.cat(kept)[:need].reshape(n_series, length, -1)
    return SubgoalSeries.ordered(pts.tolist(), labels=labels)
