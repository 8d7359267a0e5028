"""``shaping.subgoals=<file>`` for a Gymnasium job: the series and the achiever of the shaping.

This is the one function the generic path calls for its subgoals. Until the documented subgoal
file (``srs_torchrl/shaping/subgoal_file.py``: box / radius / exact achievers over observation
entries, ``module:function`` predicates) lands, it reads a minimal YAML/JSON of the same idea::

    achiever: {kind: box, indices: [0], half_widths: [0.05]}   # or kind: radius (radius: r) | exact
    series:                                                    # each an ordered list of subgoal states
      - [[-0.9], [0.3]]                                       # (the selected observation dims)
      - [[-1.1], [0.0]]

and the achiever's kind, indices, radius or half-widths may come from ``env.achiever`` instead.
"""
from __future__ import annotations

import json
from pathlib import Path

import yaml
from omegaconf import DictConfig

from srs_torchrl.shaping import Achiever, SubgoalSeries, make_achiever

__all__ = ["gym_subgoals", "read_subgoal_yaml", "shipped_subgoal_file"]


def read_subgoal_yaml(path: str | Path, env_achiever: dict | None = None) -> tuple[SubgoalSeries, Achiever]:
    """The stopgap file format above -> (series ``[S, K, d]``, achiever); each error names the entry.

    Examples:
        >>> import tempfile, os
        >>> p = os.path.join(tempfile.mkdtemp(), "s.yaml")
        >>> text = "achiever: {kind: box, indices: [0], half_widths: [0.1]}\\nseries: [[[-0.5], [0.4]]]\\n"
        >>> _ = open(p, "w").write(text)
        >>> series, achiever = read_subgoal_yaml(p)
        >>> series.centres.shape, type(achiever).__name__
        (torch.Size([1, 2, 1]), 'BoxAchiever')
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"shaping.subgoals={str(path)!r}: no such file (env=gym has no shipped subgoals)")
    text = path.read_text()
    try:
        data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    except (ValueError, yaml.YAMLError) as e:
        raise ValueError(f"shaping.subgoals={str(path)!r}: not valid YAML/JSON ({e})") from None
    if not isinstance(data, dict) or "series" not in data:
        raise ValueError(f"shaping.subgoals={str(path)!r}: expected a mapping with a 'series' list")
    a = {k: v for k, v in (env_achiever or {}).items() if v is not None}
    a.update(data.get("achiever") or {})
    series = data["series"]
    if not isinstance(series, list) or not series:
        raise ValueError(f"shaping.subgoals={str(path)!r}: 'series' must be a non-empty list of series")
    for i, s in enumerate(series):
        if not isinstance(s, list) or not s or not all(isinstance(c, list) and c for c in s):
            raise ValueError(f"shaping.subgoals={str(path)!r}: series {i + 1} must be a non-empty list of "
                             f"subgoal states (lists of numbers)")
    dims = {len(c) for s in series for c in s}
    if len(dims) != 1:
        raise ValueError(f"shaping.subgoals={str(path)!r}: subgoal states of different sizes {sorted(dims)}")
    try:
        achiever = make_achiever(a.get("kind", "exact"), radius=a.get("radius"), half_widths=a.get("half_widths"),
                                 indices=a.get("indices"))
    except ValueError as e:
        raise ValueError(f"shaping.subgoals={str(path)!r}: achiever: {e}") from None
    if achiever.indices is not None and len(achiever.indices) != dims.pop():
        raise ValueError(f"shaping.subgoals={str(path)!r}: subgoal states have another size than the achiever's "
                         f"indices {achiever.indices}")
    return SubgoalSeries.ordered(series, labels=list(range(len(series)))), achiever


def shipped_subgoal_file(name: str, what: str) -> Path:
    """The path of a preset's subgoal file: as given where it exists, else inside the package
    (``data/doorkey/human_subgoals.yaml`` -> ``<srs_torchrl>/data/doorkey/human_subgoals.yaml``).

    Examples:
        >>> shipped_subgoal_file("data/doorkey/human_subgoals.yaml", "x").name
        'human_subgoals.yaml'
    """
    from importlib import resources

    path = Path(name)
    if path.is_file():
        return path
    inside = Path(str(resources.files("srs_torchrl"))) / name
    if inside.is_file():
        return inside
    raise ValueError(f"{what}={name!r}: no such file (neither from here nor inside the srs_torchrl package)")


def gym_subgoals(cfg: DictConfig, observation_space=None):
    """The subgoals ``shaping.subgoals`` names for ``env=gym``: a :class:`SubgoalFile` of the documented
    format (``docs/subgoal_files.md``: regions or predicates, checked against ``observation_space``),
    or ``(series, achiever)`` of the earlier minimal format (a top-level ``achiever``)."""
    source = cfg.shaping.subgoals
    shipped = dict(cfg.env.get("subgoal_files") or {})
    if source in shipped:
        source = str(shipped_subgoal_file(shipped[source], f"env.subgoal_files.{source}"))
    elif source in ("human", "random", "generate"):
        known = f" (this preset ships {', '.join(sorted(shipped))})" if shipped else ""
        raise ValueError(f"shaping.subgoals={source}: env=gym has no shipped or generated {source} subgoals for "
                         f"{cfg.env.id}{known}; give shaping.subgoals=<file.yaml> (docs/own_task.md), or shaping=none")
    path = Path(source)
    if path.is_file() and path.suffix != ".json":
        doc = yaml.safe_load(path.read_text())
        if isinstance(doc, dict) and "achiever" not in doc:
            from srs_torchrl.shaping.subgoal_file import load_subgoal_file

            return load_subgoal_file(path, observation_space)
    env_achiever = {k: cfg.env.achiever[k] for k in ("kind", "radius", "half_widths", "indices")}
    env_achiever = {k: (list(v) if hasattr(v, "__len__") and not isinstance(v, str) else v)
                    for k, v in env_achiever.items()}
    series, achiever = read_subgoal_yaml(source, env_achiever)
    from srs_torchrl.shaping.subgoal_file import SubgoalFile

    return SubgoalFile(series, achiever, None, [], [[] for _ in range(series.num_series)], str(source))
