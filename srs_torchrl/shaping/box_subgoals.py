"""Box subgoals over chosen observation dims (pick-and-place): the JSON schema and random series.

A box subgoal names observation indices, a target per index and a half-width per index; it is
achieved when ``|obs[i] - target[i]| <= half_width[i]`` for every listed index. Series of box
subgoals become a :class:`SubgoalSeries` over the union of the indices of all subgoals, with
per-subgoal half-widths ``[N, K, d]`` (``inf`` on the dims a subgoal does not list) for a
:class:`~srs_torchrl.shaping.achievers.BoxAchiever`.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import torch

from srs_torchrl.shaping.series import SubgoalSeries

__all__ = ["BoxSubgoals", "paper_box_subgoal_file", "random_box_subgoals", "read_box_subgoals"]


@dataclass
class BoxSubgoals:
    """Box subgoal series: ``series`` over ``indices``, with ``half_widths [N, K, d]``."""

    series: SubgoalSeries
    half_widths: torch.Tensor
    indices: list[int]
    names: list[list[str]]

    def repeat(self, times: int) -> BoxSubgoals:
        """Each series ``times`` times in a row (as :meth:`SubgoalSeries.repeat`)."""
        return BoxSubgoals(self.series.repeat(times), self.half_widths.repeat_interleave(times, 0), self.indices,
                           [n for n in self.names for _ in range(times)])


def paper_box_subgoal_file(domain: str = "pickplace") -> Path:
    """The shipped participants' subgoals of a box-subgoal domain (``data/<domain>/human_subgoals.json``)."""
    path = Path(str(resources.files("srs_torchrl") / "data" / domain / "human_subgoals.json"))
    if not path.is_file():
        raise ValueError(f"domain={domain!r} has no shipped box subgoal file ({path})")
    return path


def _bad(path, msg):
    return ValueError(f"{path}: {msg}")


def read_box_subgoals(path: str | Path, obs_dim: int | None = None, margin: float | None = None) -> BoxSubgoals:
    """Reads box subgoal series from the JSON schema of ``data/pickplace/human_subgoals.json``.

    ``{"series": [{"series": <label>, "subgoals": [{"name", "indices", "target", "half_width"}, ...]}, ...]}``.
    ``margin`` replaces every half-width (the paper's text states a margin of +-0.01; the
    authors' code used the file's values). ``obs_dim`` checks the indices.

    Examples:
        >>> box = read_box_subgoals(paper_box_subgoal_file("pickplace"), obs_dim=25)
        >>> box.indices, box.series.num_subgoals, box.half_widths[0, 0].tolist()
        ([6, 7, 8, 9, 10], 2, [0.07000000029802322, 0.07000000029802322, 0.07000000029802322, inf, inf])
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"subgoal file {str(path)!r} does not exist")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise _bad(path, f"not valid JSON ({e})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("series"), list) or not doc["series"]:
        raise _bad(path, 'expected {"series": [{"series": <label>, "subgoals": [...]}, ...]} with at least one series')
    if margin is not None and not (math.isfinite(margin) and margin > 0):
        raise ValueError(f"margin={margin} must be finite and > 0")
    parsed, labels = [], []
    for n, entry in enumerate(doc["series"]):
        subgoals = entry.get("subgoals") if isinstance(entry, dict) else None
        if not isinstance(subgoals, list) or not subgoals:
            raise _bad(path, f"series #{n} has no subgoals")
        labels.append(int(entry.get("series", n)))
        rows = []
        for k, sg in enumerate(subgoals):
            try:
                idx = [int(i) for i in sg["indices"]]
                target = [float(v) for v in sg["target"]]
                hw = [float(v) for v in sg["half_width"]]
            except (KeyError, TypeError, ValueError):
                raise _bad(path, f"series {labels[-1]} subgoal {k + 1}: expected indices, target and half_width "
                                 f"lists of numbers, got {sg}") from None
            if not (len(idx) == len(target) == len(hw)) or not idx or len(set(idx)) != len(idx):
                raise _bad(path, f"series {labels[-1]} subgoal {k + 1}: indices, target and half_width must have "
                                 f"the same non-zero length and distinct indices")
            if obs_dim is not None and any(not 0 <= i < obs_dim for i in idx):
                raise _bad(path, f"series {labels[-1]} subgoal {k + 1}: indices {idx} outside the observation's "
                                 f"{obs_dim} dims")
            if not all(math.isfinite(v) for v in target) or not all(math.isfinite(v) and v > 0 for v in hw):
                raise _bad(path, f"series {labels[-1]} subgoal {k + 1}: targets must be finite and half-widths > 0")
            if margin is not None:
                hw = [float(margin)] * len(hw)
            rows.append((str(sg.get("name", f"subgoal{k + 1}")), dict(zip(idx, target)), dict(zip(idx, hw))))
        parsed.append(rows)
    return _assemble(parsed, labels)


def _assemble(parsed: list, labels: list[int]) -> BoxSubgoals:
    indices = sorted({i for rows in parsed for _, t, _ in rows for i in t})
    pos = {i: j for j, i in enumerate(indices)}
    k_max = max(len(rows) for rows in parsed)
    centres, hws = [], torch.full((len(parsed), k_max, len(indices)), math.inf)
    for n, rows in enumerate(parsed):
        series = []
        for k, (_, target, hw) in enumerate(rows):
            c = [0.0] * len(indices)
            for i, v in target.items():
                c[pos[i]] = v
                hws[n, k, pos[i]] = hw[i]
            series.append(c)
        centres.append(series)
    return BoxSubgoals(SubgoalSeries.ordered(centres, labels=labels), hws, indices,
                       [[name for name, _, _ in rows] for rows in parsed])


def random_box_subgoals(template: BoxSubgoals, low: torch.Tensor, high: torch.Tensor, n_series: int, seed: int,
                        labels: list[int] | None = None) -> BoxSubgoals:
    """``n_series`` random series shaped like ``template``'s first series (RSRS).

    Each random subgoal constrains the same observation dims with the same half-widths as the
    template's subgoal of the same position; its targets are uniform within ``[low, high]``
    (full-observation ``[D]`` tensors: the range the observation actually takes, e.g. from
    :func:`srs_torchrl.envs.fetch.observation_ranges`), so every random subgoal lies where the
    observation goes: RSRS is a real control, not "no shaping". A seeded generator of its own.

    Examples:
        >>> box = read_box_subgoals(paper_box_subgoal_file("pickplace"))
        >>> rnd = random_box_subgoals(box, -torch.ones(25), torch.ones(25), n_series=3, seed=0)
        >>> rnd.series.centres.shape, bool((rnd.half_widths == box.half_widths[:1]).all())
        (torch.Size([3, 2, 5]), True)
    """
    if n_series < 1:
        raise ValueError(f"n_series={n_series} must be >= 1")
    low, high = torch.as_tensor(low, dtype=torch.float64), torch.as_tensor(high, dtype=torch.float64)
    if bool((high < low).any()):
        raise ValueError("observation range has high < low")
    g = torch.Generator().manual_seed(int(seed))
    k = int(template.series.lengths[0])
    hw0 = template.half_widths[0, :k]
    idx = torch.tensor(template.indices)
    lo, hi = low[idx], high[idx]
    parsed = []
    for _ in range(n_series):
        rows = []
        for j in range(k):
            u = torch.rand(len(idx), generator=g, dtype=torch.float64)
            centre = lo + (hi - lo) * u
            listed = torch.isfinite(hw0[j])
            target = {int(i): float(c) for i, c, on in zip(idx, centre, listed) if on}
            hw = {int(i): float(h) for i, h, on in zip(idx, hw0[j], listed) if on}
            rows.append((f"random{j + 1}", target, hw))
        parsed.append(rows)
    out = _assemble(parsed, list(range(n_series)) if labels is None else list(labels))
    if out.indices != template.indices:  # a template subgoal list without some index: keep the layout
        raise ValueError("random series lost an index of the template")
    return out
