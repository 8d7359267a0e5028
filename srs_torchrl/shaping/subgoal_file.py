"""Subgoal files for any Gymnasium env: regions over observation dims, or named predicates.

A subgoal file (YAML or JSON; ``docs/subgoal_files.md``) lists one or more series of subgoals.
Each subgoal is one of

- ``box``: ``low <= obs[i] <= high`` on every listed index ``i`` (``indices``, ``low``, ``high``);
- ``radius``: ``||obs[indices] - centre|| < radius`` (``indices``, ``centre``, ``radius``);
- ``exact``: ``obs[indices] == value`` (``indices``, ``value``; discrete observations);
- ``predicate``: ``module:function`` called as ``function(env, obs, info, **args)`` after every
  reset and step, for subgoals that are not regions of the observation ("has the key",
  "door open"; :class:`srs_torchrl.gym.SubgoalPredicates` evaluates them into a flag vector).

Indices count the observation flattened (row-major), or the entry ``observation:`` names in a
``Dict`` observation space. A series is totally ordered (the default), or a partial order or a
branching path (``order: partial | branching`` with ``edges`` between subgoals, by name or
position), as :class:`~srs_torchrl.shaping.series.SubgoalSeries` has them.

:func:`load_subgoal_file` checks everything it can before training (the file parses, every
entry has a known kind, the right dims, lies inside the Gymnasium observation space, every
predicate imports, is callable and takes ``(env, obs, info, **args)``) and raises
:class:`SubgoalFileError` naming the entry and the reason. It returns a :class:`SubgoalFile`:
the series and the achiever that :class:`~srs_torchrl.shaping.transform.SubgoalShaping` and
:class:`srs_torchrl.gym.SubgoalShapingWrapper` take, and the predicates, if any.

This module imports no Gymnasium (a space is only inspected when one is given).
"""
from __future__ import annotations

import importlib
import inspect
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from srs_torchrl.shaping.achievers import REGION_KINDS, Achiever, FlagAchiever, RegionAchiever
from srs_torchrl.shaping.series import SubgoalSeries

__all__ = ["FLAGS_KEY", "Predicate", "SUBGOAL_KINDS", "SubgoalFile", "SubgoalFileError", "load_subgoal_file",
           "parse_subgoal_doc", "resolve_predicate"]

#: The kinds of subgoal a file may name.
SUBGOAL_KINDS = (*REGION_KINDS, "predicate")
#: The default entry (``info`` key, then tensordict entry) that holds the predicates' flags.
FLAGS_KEY = "subgoal_flags"
ORDERS = ("total", "partial", "branching")


class SubgoalFileError(ValueError):
    """A subgoal file that cannot be used: the message names the file, the entry and the reason."""


@dataclass(frozen=True)
class Predicate:
    """A named predicate ``function(env, obs, info, **args) -> bool`` of a subgoal file.

    Examples:
        >>> p = Predicate("operator:truth", resolve_predicate("operator:truth", nargs=1), {})
        >>> p.spec
        'operator:truth'
    """

    spec: str  # "module:function"
    function: Callable = field(compare=False)
    args: dict = field(default_factory=dict, compare=False)

    def __call__(self, env, obs, info) -> bool:
        return bool(self.function(env, obs, info, **self.args))

    @property
    def key(self) -> tuple:
        """What makes two predicates the same flag: the name and the arguments."""
        return self.spec, json.dumps(self.args, sort_keys=True, default=str)


def resolve_predicate(spec: str, args: Mapping | None = None, nargs: int = 3) -> Callable:
    """Imports ``module:function`` (``function`` may be dotted: ``module:Class.method``) and checks
    that it is callable with ``nargs`` positional arguments and ``args``; raises ``ValueError``
    with the reason.

    Examples:
        >>> resolve_predicate("math:isfinite", nargs=1)(1.0)
        True
        >>> resolve_predicate("math:nothing_here")
        Traceback (most recent call last):
        ...
        ValueError: predicate 'math:nothing_here': module 'math' has no attribute 'nothing_here'
    """
    if not isinstance(spec, str) or spec.count(":") != 1 or not all(spec.split(":")):
        raise ValueError(f"predicate {spec!r}: expected 'module:function' (e.g. "
                         f"'srs_torchrl.envs.minigrid_predicates:has_key')")
    module_name, attr = spec.split(":")
    try:
        obj = importlib.import_module(module_name)
    except Exception as e:  # noqa: BLE001 - any import failure is the user's file's problem: name it
        raise ValueError(f"predicate {spec!r}: cannot import module {module_name!r} ({type(e).__name__}: {e})") from None
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"predicate {spec!r}: module {module_name!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise ValueError(f"predicate {spec!r}: {attr!r} is a {type(obj).__name__}, not a callable")
    try:
        inspect.signature(obj).bind(*([None] * nargs), **dict(args or {}))
    except TypeError as e:
        raise ValueError(f"predicate {spec!r}: cannot be called as {attr}(env, obs, info"
                         f"{''.join(f', {k}=...' for k in (args or {}))}): {e}") from None
    except ValueError:  # a builtin without a signature: accept it, it fails at the first call if wrong
        pass
    return obj


@dataclass
class SubgoalFile:
    """What a subgoal file gives: the series, their achiever and, for predicates, the flags.

    Attributes:
        series: the file's series (one row per series, padded to the longest).
        achiever: a :class:`RegionAchiever` over ``indices`` for region files, a
            :class:`FlagAchiever` over the predicates' flags for predicate files.
        in_key: the entry the achiever reads: the observation entry (``None``: the whole
            observation; the transform's ``"observation"``) or the flags' key.
        predicates: the distinct predicates, flag ``i`` is ``predicates[i]`` (empty for regions).
        names: the subgoals' names, per series.
        source: the file (for messages).

    Examples:
        >>> doc = {"subgoals": [{"name": "left", "kind": "box", "indices": [0], "low": [-1.2], "high": [-0.9]},
        ...                     {"name": "top", "kind": "box", "indices": [0], "low": [0.4], "high": [0.6]}]}
        >>> sf = parse_subgoal_doc(doc)
        >>> sf.series.num_subgoals, sf.names, sf.is_predicate
        (2, [['left', 'top']], False)
        >>> sf.achiever(torch.tensor([[-1.0, 0.0], [0.5, 0.0]]), sf.series.centres).tolist()
        [[True, False], [False, True]]
    """

    series: SubgoalSeries
    achiever: Achiever
    in_key: str | None
    predicates: list[Predicate]
    names: list[list[str]]
    source: str = "<subgoals>"

    @property
    def is_predicate(self) -> bool:
        """True when the subgoals are predicates (the env needs :class:`srs_torchrl.gym.SubgoalPredicates`)."""
        return bool(self.predicates)

    def repeat(self, times: int) -> SubgoalFile:
        """Each series ``times`` times in a row, with its achiever row (as :meth:`SubgoalSeries.repeat`):
        ``runs`` independent runs per series in one batched env."""
        index = torch.arange(self.series.num_series).repeat_interleave(int(times))
        return SubgoalFile(self.series.repeat(times), self.achiever.rows(index), self.in_key, self.predicates,
                           [n for n in self.names for _ in range(times)], self.source)

    @property
    def tensordict_key(self) -> str:
        """The entry a :class:`SubgoalShaping` over a TorchRL ``GymEnv`` reads (``in_key``)."""
        return "observation" if self.in_key is None else self.in_key

    def transform(self, potential=None, gamma: float = 0.99, **kwargs):
        """A :class:`~srs_torchrl.shaping.transform.SubgoalShaping` of these subgoals (``in_key`` set).

        For predicates the env must carry the flags: wrap the Gymnasium env with
        :meth:`wrap_predicates` before TorchRL's ``GymWrapper``, and read them with
        :meth:`info_reader` (``env.set_info_dict_reader(sf.info_reader())``).
        """
        from srs_torchrl.shaping.transform import SubgoalShaping

        kwargs.setdefault("in_key", self.tensordict_key)
        return SubgoalShaping(self.series, achiever=self.achiever, potential=potential, gamma=gamma, **kwargs)

    def wrap_predicates(self, env):
        """``env`` with :class:`srs_torchrl.gym.SubgoalPredicates` of the file's predicates (as is without)."""
        if not self.predicates:
            return env
        from srs_torchrl.gym.predicates import SubgoalPredicates

        return SubgoalPredicates(env, self.predicates, info_key=self.in_key)

    def info_reader(self, batch_size: tuple[int, ...] = ()):
        """TorchRL's ``default_info_dict_reader`` for the flags, with their spec (no dummy rollout).

        ``batch_size``: the env's batch (a vectorised Gymnasium env's ``(num_envs,)``).
        """
        if not self.predicates:
            raise ValueError(f"{self.source}: the subgoals are observation regions; there are no flags to read")
        from torchrl.data import Unbounded
        from torchrl.envs import default_info_dict_reader

        shape = (*batch_size, len(self.predicates))
        return default_info_dict_reader([self.in_key], spec=[Unbounded(shape=shape, dtype=torch.bool)])


# -- reading -----------------------------------------------------------------------------------
def load_subgoal_file(path: str | Path, observation_space=None) -> SubgoalFile:
    """Reads and checks a subgoal file (``.yaml``/``.yml``/``.json``; anything else is read as YAML).

    Args:
        path: the file.
        observation_space: the env's Gymnasium observation space; with it, indices, boxes and
            centres are checked against the space (None: only the file's own consistency).

    Raises:
        SubgoalFileError: naming the file, the entry (series, subgoal number and name) and
            the reason.

    Examples:
        >>> import os, tempfile
        >>> with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        ...     _ = f.write("subgoals:\\n  - {name: key, kind: predicate, predicate: 'operator:truth'}\\n")
        >>> try:
        ...     load_subgoal_file(f.name)
        ... except SubgoalFileError as e:
        ...     print(str(e).split(": ", 1)[1])
        ... finally:
        ...     os.unlink(f.name)
        series 0, subgoal 1 'key': predicate 'operator:truth': cannot be called as truth(env, obs, info): too many positional arguments
    """
    path = Path(path)
    if not path.is_file():
        raise SubgoalFileError(f"subgoal file {str(path)!r} does not exist")
    text = path.read_text()
    if path.suffix.lower() == ".json":
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as e:
            raise SubgoalFileError(f"{path}: not valid JSON ({e})") from None
    else:
        import yaml

        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as e:
            raise SubgoalFileError(f"{path}: not valid YAML ({' '.join(str(e).split())})") from None
    return parse_subgoal_doc(doc, observation_space, source=str(path))


def parse_subgoal_doc(doc: Any, observation_space=None, source: str = "<subgoals>") -> SubgoalFile:
    """Checks a parsed subgoal document (the dict a file holds) and builds its :class:`SubgoalFile`.

    Examples:
        >>> sf = parse_subgoal_doc({"series": [
        ...     {"label": 7, "subgoals": [{"kind": "exact", "value": 25}, {"kind": "exact", "value": 62}]}]})
        >>> sf.series.labels.tolist(), sf.series.centres.flatten().tolist()
        ([7], [25.0, 62.0])
    """
    def fail(msg):
        return SubgoalFileError(f"{source}: {msg}")

    if not isinstance(doc, Mapping):
        raise fail('expected a mapping with "series: [...]" or "subgoals: [...]" at the top, '
                   f"got {type(doc).__name__}")
    known = {"series", "subgoals", "observation", "flags_key", "description"}
    unknown = sorted(set(doc) - known)
    if unknown:
        raise fail(f"unknown top-level key(s) {unknown}: expected some of {sorted(known)}")
    if ("series" in doc) == ("subgoals" in doc):
        raise fail('give either "series: [...]" (several series) or "subgoals: [...]" (one series), not both')
    entries = doc["series"] if "series" in doc else [{"subgoals": doc["subgoals"]}]
    if not isinstance(entries, list) or not entries:
        raise fail('"series" must be a non-empty list of {label, order, edges, subgoals}')
    obs_key = doc.get("observation")
    flags_key = doc.get("flags_key", FLAGS_KEY)
    if obs_key is not None and not isinstance(obs_key, str):
        raise fail(f"observation={obs_key!r}: expected the name of an entry of a Dict observation space")
    if not isinstance(flags_key, str) or not flags_key:
        raise fail(f"flags_key={flags_key!r}: expected a non-empty string")
    bounds = _space_bounds(observation_space, obs_key, fail)

    parsed = []  # per series: (label, order, edges, [(name, kind, body)])
    predicates: dict[tuple, int] = {}
    pred_list: list[Predicate] = []
    for n, entry in enumerate(entries):
        if not isinstance(entry, Mapping):
            raise fail(f"series {n}: expected a mapping with 'subgoals', got {type(entry).__name__}")
        bad_keys = sorted(set(entry) - {"label", "order", "edges", "subgoals", "name"})
        if bad_keys:
            raise fail(f"series {n}: unknown key(s) {bad_keys}: expected label, order, edges, subgoals")
        label = entry.get("label", n)
        if isinstance(label, bool) or not isinstance(label, int):
            raise fail(f"series {n}: label={label!r} must be an integer")
        where = f"series {label}"
        order = entry.get("order", "total")
        if order not in ORDERS:
            raise fail(f"{where}: order={order!r}: expected one of {ORDERS}")
        subgoals = entry.get("subgoals")
        if not isinstance(subgoals, list) or not subgoals:
            raise fail(f"{where}: 'subgoals' must be a non-empty list")
        rows, names = [], []
        for k, sg in enumerate(subgoals):
            name = sg.get("name", f"subgoal{k + 1}") if isinstance(sg, Mapping) else f"subgoal{k + 1}"
            at = f"{where}, subgoal {k + 1} {str(name)!r}"
            if not isinstance(sg, Mapping):
                raise fail(f"{at}: expected a mapping with 'kind', got {sg!r}")
            if not isinstance(name, str) or not name:
                raise fail(f"{at}: name must be a non-empty string")
            if name in names:
                raise fail(f"{at}: the name is used twice in the series")
            names.append(name)
            kind = sg.get("kind")
            if kind not in SUBGOAL_KINDS:
                raise fail(f"{at}: kind={kind!r}: expected one of {list(SUBGOAL_KINDS)}")
            try:
                if kind == "predicate":
                    pred = _predicate(sg)
                    if pred.key not in predicates:
                        predicates[pred.key] = len(pred_list)
                        pred_list.append(pred)
                    rows.append((name, kind, predicates[pred.key]))
                else:
                    rows.append((name, kind, _region(kind, sg, bounds)))
            except ValueError as e:
                raise fail(f"{at}: {e}") from None
        edges = _edges(entry.get("edges"), order, names, lambda m, w=where: fail(f"{w}: {m}"))
        parsed.append((label, order, edges, rows))

    kinds = {kind == "predicate" for _, _, _, rows in parsed for _, kind, _ in rows}
    if len(kinds) > 1:
        raise fail("the file mixes predicates and observation regions (box, radius, exact): a file's subgoals "
                   "are all regions of the observation or all predicates (write a region as a predicate "
                   "to mix them)")
    if kinds == {True}:
        if obs_key is not None:
            raise fail("'observation' names the entry that regions read; predicate subgoals read the env itself")
        return _assemble_predicates(parsed, pred_list, flags_key, source, fail)
    return _assemble_regions(parsed, obs_key, bounds, source, fail)


# -- entries -----------------------------------------------------------------------------------
def _numbers(sg: Mapping, key: str, length: int | None = None) -> list[float]:
    if key not in sg:
        raise ValueError(f"missing {key!r}")
    value = sg[key]
    values = value if isinstance(value, list) else [value]
    try:
        out = [float(v) for v in values if not isinstance(v, bool)]
    except (TypeError, ValueError):
        raise ValueError(f"{key}={value!r}: expected a number or a list of numbers") from None
    if len(out) != len(values) or not out:
        raise ValueError(f"{key}={value!r}: expected a number or a non-empty list of numbers")
    if any(math.isnan(v) for v in out):
        raise ValueError(f"{key}={value!r}: NaN")
    if length is not None and len(out) != length:
        raise ValueError(f"{key} has {len(out)} values but indices has {length}: wrong dims")
    return out


REGION_FIELDS = {"box": ("low", "high"), "radius": ("centre", "radius"), "exact": ("value",)}


def _region(kind: str, sg: Mapping, bounds) -> dict:
    allowed = {"name", "kind", "indices", *REGION_FIELDS[kind]}
    extra = sorted(set(sg) - allowed)
    if extra:
        raise ValueError(f"unknown key(s) {extra} for kind {kind!r}: expected {sorted(allowed)}")
    first = REGION_FIELDS[kind][0]
    width = len(_numbers(sg, first))
    if "indices" in sg:
        idx = sg["indices"] if isinstance(sg["indices"], list) else [sg["indices"]]
        if not idx or not all(isinstance(i, int) and not isinstance(i, bool) for i in idx):
            raise ValueError(f"indices={sg['indices']!r}: expected a non-empty list of integers")
        if len(set(idx)) != len(idx):
            raise ValueError(f"indices={idx}: an index is listed twice")
    else:
        idx = list(range(width))  # the first dims of the observation
    dim = None if bounds is None else bounds[0].shape[0]
    if dim is not None:
        bad = [i for i in idx if not -dim <= i < dim]
        if bad:
            raise ValueError(f"indices {bad} are outside the observation's {dim} dims: wrong dims")
        idx = [i % dim for i in idx]
        if len(set(idx)) != len(idx):
            raise ValueError(f"indices={sg['indices']}: two of them name the same dim")
    elif any(i < 0 for i in idx):
        raise ValueError(f"indices={idx}: negative indices need the observation space to resolve them")
    body = {"indices": idx}
    for key in REGION_FIELDS[kind]:
        if key == "radius":
            r = _numbers(sg, "radius")
            if len(r) != 1 or not (math.isfinite(r[0]) and r[0] > 0):
                raise ValueError(f"radius={sg['radius']!r}: expected one finite number > 0")
            body["radius"] = r[0]
        else:
            body[key] = _numbers(sg, key, len(idx))
    lo_space, hi_space, integer = (None, None, None) if bounds is None else bounds
    f32 = np.float32  # compared as the achiever compares: in float32 (a float32 space's 0.7 is 0.69999999)
    if kind == "box":
        low, high = body["low"], body["high"]
        if any(lo > hi for lo, hi in zip(low, high)):
            raise ValueError(f"low={low} > high={high} on some dim: an empty box")
        if bounds is not None:
            out = [(i, lo, hi) for i, lo, hi in zip(idx, low, high)
                   if f32(lo) < f32(lo_space[i]) or f32(hi) > f32(hi_space[i])]
            if out:
                i, lo, hi = out[0]
                raise ValueError(f"the box [{lo:g}, {hi:g}] on index {i} is outside the observation space's "
                                 f"[{lo_space[i]:g}, {hi_space[i]:g}] (use the space's bound for an open side)")
    else:
        centre = body["centre" if kind == "radius" else "value"]
        if not all(math.isfinite(v) for v in centre):
            raise ValueError(f"{'centre' if kind == 'radius' else 'value'}={centre}: must be finite")
        if bounds is not None:
            out = [(i, v) for i, v in zip(idx, centre) if f32(v) < f32(lo_space[i]) or f32(v) > f32(hi_space[i])]
            if out:
                i, v = out[0]
                raise ValueError(f"{v:g} on index {i} is outside the observation space's "
                                 f"[{lo_space[i]:g}, {hi_space[i]:g}]")
            if kind == "exact":
                frac = [(i, v) for i, v in zip(idx, centre) if integer[i] and v != round(v)]
                if frac:
                    raise ValueError(f"value {frac[0][1]:g} on index {frac[0][0]} is not an integer, and the "
                                     f"observation space is discrete: never achieved")
    return body


def _predicate(sg: Mapping) -> Predicate:
    extra = sorted(set(sg) - {"name", "kind", "predicate", "args"})
    if extra:
        raise ValueError(f"unknown key(s) {extra} for kind 'predicate': expected name, kind, predicate, args")
    if "predicate" not in sg:
        raise ValueError("missing 'predicate' ('module:function')")
    args = sg.get("args", {}) or {}
    if not isinstance(args, Mapping) or not all(isinstance(k, str) for k in args):
        raise ValueError(f"args={args!r}: expected a mapping of keyword arguments")
    spec = sg["predicate"]
    return Predicate(spec, resolve_predicate(spec, args), dict(args))


def _edges(raw, order: str, names: list[str], fail) -> list[tuple[int, int]]:
    if order == "total":
        if raw is not None:
            raise fail("'edges' needs order: partial or branching (a total order is the list's order)")
        return []
    if not isinstance(raw, list):
        raise fail(f"order={order!r} needs 'edges': a list of [before, after] pairs (names or 0-based positions)")
    out = []
    for e in raw:
        if not (isinstance(e, list) and len(e) == 2):
            raise fail(f"edge {e!r}: expected [before, after]")
        pair = []
        for v in e:
            if isinstance(v, str) and v in names:
                pair.append(names.index(v))
            elif isinstance(v, int) and not isinstance(v, bool) and 0 <= v < len(names):
                pair.append(v)
            else:
                raise fail(f"edge {e!r}: {v!r} is neither a subgoal name of the series nor a position 0..{len(names) - 1}")
        out.append(tuple(pair))
    return out


# -- the observation space ---------------------------------------------------------------------
def _space_bounds(space, key, fail):
    """``(low [D], high [D], integer [D])`` of the (entry of the) space, flattened; None without a space."""
    if space is None:
        return None
    from gymnasium import spaces

    if key is not None:
        if not isinstance(space, spaces.Dict):
            raise fail(f"observation={key!r} names an entry, but the observation space is a {type(space).__name__}")
        if key not in space.spaces:
            raise fail(f"observation={key!r} is not an entry of the observation space: {list(space.spaces)}")
        space = space.spaces[key]
    if isinstance(space, spaces.Box):
        low, high = np.asarray(space.low, np.float64).ravel(), np.asarray(space.high, np.float64).ravel()
        integer = np.full(low.shape, np.issubdtype(space.dtype, np.integer))
    elif isinstance(space, spaces.Discrete):
        low = np.array([float(space.start)])
        high = low + float(space.n) - 1
        integer = np.array([True])
    elif isinstance(space, spaces.MultiDiscrete):
        low = np.asarray(getattr(space, "start", np.zeros_like(space.nvec)), np.float64).ravel()
        high = low + np.asarray(space.nvec, np.float64).ravel() - 1
        integer = np.ones(low.shape, bool)
    elif isinstance(space, spaces.MultiBinary):
        low = np.zeros(int(np.prod(space.shape)))
        high, integer = low + 1, np.ones(low.shape, bool)
    else:
        return _NoRegions(type(space).__name__, fail)
    return low, high, integer


class _NoRegions:
    """The bounds of a space that regions cannot read (a Dict without ``observation:``, Text...):
    an error on the first region, none for predicates."""

    def __init__(self, name, fail):
        self.name, self.fail = name, fail

    def __getitem__(self, i):
        raise ValueError(f"box, radius and exact subgoals read a Box, Discrete, MultiDiscrete or MultiBinary "
                        f"observation; this one is a {self.name} (name an entry with 'observation:', or use "
                        f"predicates)")

    def __iter__(self):
        return iter((self[0],))


# -- assembling --------------------------------------------------------------------------------
def _series_of(order, rows, edges, label):
    if order == "total":
        return SubgoalSeries.ordered([rows], labels=[label])
    build = SubgoalSeries.partial_order if order == "partial" else SubgoalSeries.branching
    return build(rows, edges, label=label)


def _stack(parts: list[SubgoalSeries], fail) -> SubgoalSeries:
    """Series of possibly different lengths in one batch (padded slots are unreachable)."""
    if len({p.is_partial_order for p in parts}) > 1:
        raise fail("the file mixes partial orders with total orders or branching paths: their abstract states "
                   "differ (a set of subgoals, a last subgoal); put them in separate files")
    if len(parts) == 1:
        return parts[0]
    k, d = max(p.num_subgoals for p in parts), parts[0].state_dim
    centres = torch.zeros(len(parts), k, d)
    successors = torch.zeros(len(parts), k + 1, k + 1, dtype=torch.bool)
    requires = torch.zeros(len(parts), k, dtype=torch.int64) if parts[0].is_partial_order else None
    for n, p in enumerate(parts):
        kn = p.num_subgoals
        centres[n, :kn] = p.centres[0]
        successors[n, : kn + 1, : kn + 1] = p.successors[0]
        if requires is not None:
            requires[n, :kn] = p.requires[0]
    return SubgoalSeries(centres, successors, torch.cat([p.labels for p in parts]), requires)


def _build(parsed, centre_of, fail) -> SubgoalSeries:
    parts = []
    for label, order, edges, rows in parsed:
        try:
            parts.append(_series_of(order, [centre_of(kind, body) for _, kind, body in rows], edges, label))
        except ValueError as e:
            raise fail(f"series {label}: {e}") from None
    labels = [int(p.labels[0]) for p in parts]
    if len(set(labels)) != len(labels):
        raise fail(f"series labels {labels} repeat: give each series its own label")
    return _stack(parts, fail)


def _assemble_predicates(parsed, predicates, flags_key, source, fail) -> SubgoalFile:
    series = _build(parsed, lambda kind, flag: [float(flag)], fail)
    return SubgoalFile(series, FlagAchiever(len(predicates)), flags_key, predicates,
                       [[name for name, _, _ in rows] for _, _, _, rows in parsed], source)


def _assemble_regions(parsed, obs_key, bounds, source, fail) -> SubgoalFile:
    indices = sorted({i for _, _, _, rows in parsed for _, _, body in rows for i in body["indices"]})
    pos = {i: j for j, i in enumerate(indices)}
    d = len(indices)
    # The centre of a dim a subgoal does not constrain is never compared; it is put inside the
    # space (its middle, or 0 clipped into it) so that the transform's spec check accepts it.
    filler = np.zeros(d)
    if bounds is not None:
        lo, hi = bounds[0][indices], bounds[1][indices]
        filler = np.where(np.isfinite(lo) & np.isfinite(hi), (lo + hi) / 2, np.clip(0.0, lo, hi))
    k = max(len(rows) for _, _, _, rows in parsed)
    n = len(parsed)
    kind = torch.zeros(n, k, dtype=torch.long)
    mask = torch.zeros(n, k, d, dtype=torch.bool)
    low, high = torch.zeros(n, k, d), torch.zeros(n, k, d)
    radius = torch.ones(n, k)

    def centre_of(kind_name, body):
        c = filler.copy()
        values = body["centre"] if kind_name == "radius" else body.get("value")
        for q, i in enumerate(body["indices"]):
            c[pos[i]] = (body["low"][q] + body["high"][q]) / 2 if kind_name == "box" else values[q]
        return c.tolist()

    for s, (_, _, _, rows) in enumerate(parsed):
        for j, (_, kind_name, body) in enumerate(rows):
            kind[s, j] = REGION_KINDS.index(kind_name)
            for q, i in enumerate(body["indices"]):
                mask[s, j, pos[i]] = True
                if kind_name == "box":
                    low[s, j, pos[i]], high[s, j, pos[i]] = body["low"][q], body["high"][q]
            if kind_name == "radius":
                radius[s, j] = body["radius"]
    series = _build(parsed, centre_of, fail)
    achiever = RegionAchiever(kind, mask, low, high, radius, indices=indices)
    return SubgoalFile(series, achiever, obs_key, [], [[name for name, _, _ in rows] for _, _, _, rows in parsed],
                       source)
