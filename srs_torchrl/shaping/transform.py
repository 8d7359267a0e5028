"""``SubgoalShaping``: subgoal-based potential shaping as a TorchRL transform."""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs.transforms import Transform

from srs_torchrl.shaping.achievers import Achiever, BoxAchiever, ExactAchiever
from srs_torchrl.shaping.learned_potential import LearnedPotential
from srs_torchrl.shaping.potentials import CounterPotential, NaivePotential, NaiveTransitionPotential, Potential
from srs_torchrl.shaping.series import SubgoalSeries
from srs_torchrl.jit import njit, numba_available

__all__ = ["SubgoalShaping", "STATE_ENTRIES", "TERMINAL_POTENTIALS", "advance_subgoals", "advance_one",
           "initial_subgoal_state", "may_count_one", "lookup_step_one", "shaping_term", "shaping_term_one", "subgoal_step"]

#: ``zero``: Phi(terminal) = 0 (Grzes 2017; policy invariant in episodic tasks).
#: ``authors``: never zeroed, as in the paper authors' code.
TERMINAL_POTENTIALS = ("zero", "authors")

#: What a :class:`SubgoalShaping` keeps in the tensordict between steps: ``full`` (``subgoal_count``,
#: ``subgoal_node``, ``subgoal_potential``), ``count`` (``subgoal_count`` alone: for the counter
#: potential on ordered series, where the node is the count and ``Phi`` is ``eta`` times it), or
#: ``auto`` (``count`` where it holds, else ``full``).
STATE_ENTRIES = ("full", "count", "auto")


def advance_subgoals(hits: torch.Tensor, node: torch.Tensor, count: torch.Tensor, successors: torch.Tensor,
                     requires: torch.Tensor | None = None):
    """One step of the subgoal bookkeeping, a pure function of flat tensors.

    The one implementation of the rule of every kind of :class:`SubgoalSeries`:

    - a path (``requires`` None: ordered or branching series): ``node`` is the last subgoal
      achieved (0 for none); an achieved successor of ``node`` in ``successors`` counts;
    - a partial order (``requires`` given): ``node`` is the int64 bitmask of the subgoals
      achieved; an achieved subgoal counts when it is not in ``node`` and all its
      predecessors (``requires``) are.

    At most one subgoal counts per step: the lowest index among those that may count. At a
    reset, ``SubgoalShaping`` applies this once from the empty history (``node = count = 0``)
    with the reset observation, so a subgoal achieved by the start state counts there (and a
    second subgoal at the same state counts on the next step that achieves it).

    Args:
        hits: ``[n, K]`` bool, which (real) subgoals the new observation achieves.
        node: ``[n]`` the abstract state (see above).
        count: ``[n]`` subgoals achieved so far.
        successors: ``[n or 1, K + 1, K + 1]`` the series' graph (:class:`SubgoalSeries`).
        requires: ``[n or 1, K]`` int64 predecessor bitmasks of a partial order, or None.

    Returns:
        ``(new_node, new_count, on_subgoal)``: a subgoal that counts advances both;
        ``on_subgoal`` says whether any subgoal is achieved, order ignored (the naive
        potential's input). ``SubgoalShaping`` and the fused engine both call this.

    Examples:
        >>> succ = SubgoalSeries.ordered([[25, 62]]).successors
        >>> advance_subgoals(torch.tensor([[True, False]]), torch.tensor([0]), torch.tensor([0]), succ)
        (tensor([1]), tensor([1]), tensor([True]))
        >>> dag = SubgoalSeries.partial_order([[10], [1], [11]], edges=[(0, 2), (1, 2)])
        >>> advance_subgoals(torch.tensor([[False, True, False]]), torch.tensor([1]), torch.tensor([1]),
        ...                  dag.successors, dag.requires)  # B after A: the set {A, B}
        (tensor([3]), tensor([2]), tensor([True]))
    """
    if requires is None:
        if successors.shape[0] == 1:
            succ = successors[0][node]
        else:
            succ = successors[torch.arange(node.shape[0], device=node.device), node]
        cand = succ[:, 1:] & hits
        advance = cand.any(-1)
        # The first achieved successor (lowest index) wins; argmax on bool-as-int picks it.
        new_node = torch.where(advance, cand.to(torch.uint8).argmax(-1) + 1, node)
        return new_node, count + advance.to(count.dtype), hits.any(-1)
    bits = 1 << torch.arange(hits.shape[-1], device=node.device, dtype=torch.int64)  # [K]
    achieved = node.unsqueeze(-1) & bits  # [n, K]: the bit of each achieved subgoal, else 0
    ready = (node.unsqueeze(-1) & requires) == requires  # all predecessors achieved
    cand = hits & ready & (achieved == 0)
    advance = cand.any(-1)
    first = bits[cand.to(torch.uint8).argmax(-1)]
    new_node = torch.where(advance, node | first, node)
    return new_node, count + advance.to(count.dtype), hits.any(-1)


def shaping_term(phi: torch.Tensor, phi_next: torch.Tensor, terminated: torch.Tensor, gamma: float,
                 terminal_potential: str = "zero") -> torch.Tensor:
    """``gamma * Phi(h') - Phi(h)``, with ``Phi(h') = 0`` at a termination under ``"zero"``.

    Examples:
        >>> shaping_term(torch.tensor([0.0]), torch.tensor([1.0]), torch.tensor([False]), 0.5)
        tensor([0.5000])
    """
    if terminal_potential == "zero":
        phi_next = torch.where(terminated, 0.0, phi_next)  # a float32 +0.0, as zeros_like gave
    return gamma * phi_next - phi


def initial_subgoal_state(hits: torch.Tensor, successors: torch.Tensor, requires: torch.Tensor | None,
                          potential: Potential):
    """Node, count and ``Phi`` of the history ``h0 = [s0]`` of a reset, flat ``[n]``.

    The bookkeeping advances once from the empty history (node and count 0) with the hits of
    the reset observation, so at most one subgoal counts at a reset, as on a step; ``Phi`` is
    the potential of the result. :meth:`SubgoalShaping.initial_state` and the Gymnasium
    wrapper (``srs_torchrl.gym.SubgoalShapingWrapper``) both call this.

    Args:
        hits: ``[n, K]`` bool, which (real) subgoals the reset observation achieves.
        successors, requires: the series' graph (:func:`advance_subgoals`).
        potential: the :class:`Potential`.

    Examples:
        >>> succ = SubgoalSeries.ordered([[0, 1]]).successors
        >>> initial_subgoal_state(torch.tensor([[True, False], [False, False]]), succ, None, CounterPotential(0.5))
        (tensor([1, 0]), tensor([1, 0]), tensor([0.5000, 0.0000]))
    """
    zeros = torch.zeros(hits.shape[0], dtype=torch.long, device=hits.device)
    node, count, on_subgoal = advance_subgoals(hits, zeros, zeros, successors, requires)
    phi = potential(count, node, on_subgoal, count != 0).reshape(count.shape).to(torch.float32)
    return node, count, phi


def subgoal_step(hits: torch.Tensor, node: torch.Tensor, count: torch.Tensor, phi: torch.Tensor,
                 reward: torch.Tensor, terminated: torch.Tensor, done: torch.Tensor, successors: torch.Tensor,
                 requires: torch.Tensor | None, potential: Potential, gamma: float, terminal_potential: str = "zero"):
    """One env step of subgoal shaping on flat ``[n]`` tensors: the bookkeeping, ``Phi'`` and the term.

    The rule of :meth:`SubgoalShaping._step` (which calls this, as does the Gymnasium wrapper
    ``srs_torchrl.gym.SubgoalShapingWrapper``): :func:`advance_subgoals` on the hits of the
    next observation, the potential of the new history, then ``gamma * Phi(h') - Phi(h)`` by
    :func:`shaping_term` (``Phi(h') = 0`` at a termination under ``"zero"``; a truncation keeps
    it), or the potential's :meth:`~Potential.bonus` for a bonus that is not potential based.
    A learned potential then observes the env reward of the step (``done`` closes its segment).

    Args:
        hits: ``[n, K]`` bool, which (real) subgoals the next observation achieves.
        node, count, phi: ``[n]`` the abstract state, the count and ``Phi`` before the step.
        reward: ``[n]`` the env's own reward of the step (a learned potential's input).
        terminated, done: ``[n]`` bool; a truncation is done but not terminated.
        successors, requires: the series' graph (:func:`advance_subgoals`).
        potential: the :class:`Potential`.
        gamma: the learner's discount factor.
        terminal_potential: ``"zero"`` or ``"authors"`` (:data:`TERMINAL_POTENTIALS`).

    Returns:
        ``(new_node, new_count, phi_next, term)``, each ``[n]``; the shaped reward is
        ``reward + term``.

    Examples:
        >>> succ = SubgoalSeries.ordered([[25, 62]]).successors
        >>> f = torch.tensor([False])
        >>> subgoal_step(torch.tensor([[True, False]]), torch.tensor([0]), torch.tensor([0]), torch.tensor([0.0]),
        ...              torch.tensor([0.0]), f, f, succ, None, CounterPotential(1.0), gamma=0.9)
        (tensor([1]), tensor([1]), tensor([1.]), tensor([0.9000]))
    """
    new_node, new_count, on_subgoal = advance_subgoals(hits, node, count, successors, requires)
    phi_next = potential(new_count, new_node, on_subgoal, new_count != count).reshape(new_count.shape)
    if potential.potential_based:
        term = shaping_term(phi, phi_next, terminated, gamma, terminal_potential)
    else:  # a bonus that is not a potential difference (NaiveEntryBonus): no invariance
        term = potential.bonus(phi, phi_next)
    if not potential.stationary:  # a learned potential trains on the env reward of every step
        potential.observe(reward, node, new_node, terminated, done, gamma)
    return new_node, new_count, phi_next, term


@njit
def shaping_term_one(phi, phi_next, terminated, gamma, zero_terminal):  # pragma: no cover - compiled
    """:func:`shaping_term` for one run, in float32 (its numba twin; ``zero_terminal``: ``"zero"``)."""
    end = np.float32(0.0) if (zero_terminal and terminated) else phi_next
    return np.float32(np.float32(gamma) * end - phi)


@njit
def may_count_one(node, k, partial, requires, successors, qrow, srow):  # pragma: no cover - compiled
    """Whether subgoal ``k``, achieved, counts from abstract state ``node`` (the rule of
    :func:`advance_subgoals` for one run and subgoal: a partial order's bitmasks ``requires[qrow]``
    or a path's ``successors[srow]``)."""
    if partial:
        bit = np.int64(1) << k
        return (node & bit) == 0 and (node & requires[qrow, k]) == requires[qrow, k]
    return successors[srow, node, k + 1]


@njit
def advance_one(node, count, first, partial):  # pragma: no cover - compiled
    """The new ``(node, count)`` of :func:`advance_subgoals` for one run, given the lowest subgoal
    that counts (``first``; -1 for none)."""
    if first < 0:
        return node, count
    return ((node | (np.int64(1) << first)) if partial else np.int64(first + 1)), count + 1


@njit
def lookup_step_one(tables, row, node, count, obs):  # pragma: no cover - compiled
    """The bookkeeping of one step of one run from :meth:`SubgoalShaping.lookup_tables` (a
    ``LookupTables`` of numpy arrays): ``(new_node, new_count, Phi', ok)``, ``ok`` False where
    the count would pass the table (a cyclic series: cannot happen on the acyclic ones)."""
    new_node = tables.new_node[row, node, obs]
    advanced = tables.advanced[row, node, obs]
    new_count = count + (1 if advanced else 0)
    if new_count > tables.potential.shape[0] - 1:
        return new_node, new_count, np.float32(0.0), False
    phi = tables.potential[new_count, new_node, 1 if tables.on_subgoal[row, obs] else 0, 1 if advanced else 0]
    return new_node, new_count, phi, True


class _TableCache:
    """A step table (:meth:`SubgoalShaping._step_table`, None where the step takes the general rule)
    and what it was built from: the batch size, the potential and its ``eta``, the achiever and its
    half-widths and indices, the series' buffers and their version counters."""

    __slots__ = ("n", "table", "pot", "eta", "achiever", "hw", "indices", "tensors", "versions")

    def __init__(self, n, table, pot, achiever, tensors):
        self.n, self.table, self.pot, self.eta, self.achiever = n, table, pot, getattr(pot, "eta", None), achiever
        self.hw = achiever.half_widths if type(achiever) is BoxAchiever else None
        self.indices = None if achiever.indices is None else tuple(achiever.indices)
        self.tensors = tuple(t for t in (*tensors, self.hw) if t is not None)
        self.versions = tuple(t._version for t in self.tensors)

    def fresh(self, n: int) -> bool:
        """Whether the table still holds for a batch of ``n`` (nothing it was built from has changed)."""
        a = self.achiever
        return (n == self.n and getattr(self.pot, "eta", None) == self.eta
                and (self.hw is None or a.half_widths is self.hw)
                and (None if a.indices is None else tuple(a.indices)) == self.indices
                and all(t._version == v for t, v in zip(self.tensors, self.versions)))


def _is_chain(successors: torch.Tensor, requires: torch.Tensor | None) -> bool:
    """Whether every row of a series is a totally ordered chain (node ``v`` leads only to ``v + 1``):
    then the node of a history is its count."""
    if requires is not None:
        return False
    k = successors.shape[-1] - 1
    off_chain = successors.clone().bool()
    off_chain[..., torch.arange(k), torch.arange(k) + 1] = False
    return not bool(off_chain.any())


def _count_state_refusal(potential: Potential, successors: torch.Tensor, requires: torch.Tensor | None) -> str | None:
    """Why ``state_entries="count"`` cannot hold (None where it can): ``Phi`` must be a function of the
    count alone (the counter potential) and the node the count (an ordered series)."""
    if type(potential) is not CounterPotential:
        return (f"the {type(potential).__name__} is not a function of the count alone (only the counter potential "
                "is): its Phi must be carried")
    if not _is_chain(successors, requires):
        return "the series is not ordered (a branching path or a partial order): its node must be carried"
    return None


def _has_cycle(successors: torch.Tensor) -> bool:
    """Whether the graph of a path series (``[R, V, V]``: node ``v`` to node ``j >= 1``) has a cycle
    in any row: then a count may grow past the number of subgoals."""
    edges = successors.clone().bool()
    edges[..., 0] = False
    step = edges.to(torch.float32)
    reach = step
    for _ in range(edges.shape[-1]):
        reach = ((reach + reach @ step) > 0).to(torch.float32)
    return bool(reach.diagonal(dim1=-2, dim2=-1).any())


@njit
def table_step_kernel(obs, cols, box, centres, half_widths, valid, node, count, phi, terminated, reward,
                      new_node_t, new_count_t, phi_t, row_entries, num_nodes, num_masks, max_count, gamma,
                      zero_terminal, phi_by_count, out_node, out_count, out_phi,
                      out_reward):  # pragma: no cover - compiled
    """One step of :class:`SubgoalShaping` by its lookup tables for an exact or box achiever, all
    envs in one call (the rule of ``_step``'s torch path, the same arithmetic): the hits of
    ``obs[:, cols]`` (``|x - c| <= w`` on every dim for a box, ``x == c`` else; ``obs`` already in the
    dtype of the centres, as the achiever's ``x.to(centres.dtype)``), the hit mask, the tables'
    ``(new_node, new_count, Phi')``, then ``reward + (gamma * Phi' - Phi)`` in float32 (``Phi' = 0``
    at a termination when ``zero_terminal``). Writes ``out_node``, ``out_count`` (int64) and ``out_phi``
    (``Phi'``), ``out_reward`` (the shaped reward; float32), each ``[n, 1]``; returns False (and stops) where a
    count or node lies outside the tables (``0..max_count``, ``0..num_nodes - 1``). With ``phi_by_count``
    (``state_entries="count"``), ``phi`` is ``[max_count + 1, 1]``, ``Phi`` of each count, read at the
    env's count (and ``node`` is the count)."""
    n = obs.shape[0]
    num_subgoals = centres.shape[1]
    g32 = np.float32(gamma)
    for i in range(n):
        crow = i if centres.shape[0] > 1 else 0
        hrow = i if half_widths.shape[0] > 1 else 0
        vrow = i if valid.shape[0] > 1 else 0
        mask = 0
        for k in range(num_subgoals):
            if not valid[vrow, k]:
                continue
            hit = True
            for q in range(cols.shape[0]):
                if box:
                    if not abs(obs[i, cols[q]] - centres[crow, k, q]) <= half_widths[hrow, k, q]:
                        hit = False
                        break
                elif obs[i, cols[q]] != centres[crow, k, q]:
                    hit = False
                    break
            if hit:
                mask |= 1 << k
        if not (0 <= count[i, 0] <= max_count and 0 <= node[i, 0] < num_nodes):
            return False
        index = (count[i, 0] * num_nodes + node[i, 0]) * num_masks + mask + i * row_entries
        out_node[i, 0] = new_node_t[index]
        out_count[i, 0] = new_count_t[index]
        phi_next = phi_t[index]
        out_phi[i, 0] = phi_next
        end = np.float32(0.0) if (zero_terminal and terminated[i, 0]) else phi_next
        phi_now = phi[count[i, 0], 0] if phi_by_count else phi[i, 0]
        out_reward[i, 0] = reward[i, 0] + np.float32(g32 * end - phi_now)
    return True


class SubgoalShaping(Transform):
    """Adds ``gamma * Phi(h') - Phi(h)`` to the reward, with ``Phi`` over the subgoal history.

    The transform keeps, per env, the abstract state of the subgoal series (``subgoal_node``:
    the last subgoal achieved, 0 for none, on an ordered or branching series; the bitmask of
    the subgoals achieved on a partial order) and the number of subgoals achieved in order
    (``subgoal_count``); a step whose next observation achieves a subgoal that may count next
    advances both (at most one subgoal per step; :func:`advance_subgoals`). The potential ``Phi`` is a
    :class:`~srs_torchrl.shaping.potentials.Potential` of them (``counter``: ``eta * count``;
    ``naive``: ``eta`` on subgoal states; ``learned``: ``eta * V(node)``, trained online through
    ``Potential.observe`` with the env reward of every step). The env's own reward is kept
    under ``env_reward_key`` and ``reward_key`` receives the shaped reward. On termination the
    potential of the next state is 0 by default (``terminal_potential="zero"``); a truncation
    keeps it, so learners bootstrap through time limits.

    On full and partial resets the entries restart from the history ``h0 = [s0]`` of the reset
    observation (:meth:`initial_state`): the bookkeeping advances once from the empty history,
    so a subgoal achieved by the start state counts at the reset, and ``Phi(h0)`` is the
    potential of that history (``eta`` times the count for the counter). The first step's
    shaping is ``gamma * Phi(h1) - Phi(h0)`` as every other step's.

    Args:
        series: the subgoal series, one per env (``num_series == env batch numel``) or one for
            all envs.
        achiever: when an observation achieves a subgoal (default :class:`ExactAchiever`).
        potential: a :class:`Potential` (default ``CounterPotential(eta=1.0)``).
        gamma: the learner's discount factor.
        terminal_potential: ``"zero"`` or ``"authors"`` (never zeroed).
        in_key: the observation entry the achiever reads.
        reward_key: the reward entry to shape.
        env_reward_key: where the unshaped env reward is kept.
        count_key, node_key, potential_key: the entries this transform maintains.
        terminated_key: the termination entry (truncation is not termination).
        done_key: the done entry (ends an episode: a learned potential closes its segment).
        state_entries: which of them it keeps (:data:`STATE_ENTRIES`): ``"full"`` (default) all
            three; ``"count"`` only ``count_key``, for the counter potential on ordered series
            (the node is then the count and ``Phi`` is ``eta`` times it; anything else is refused,
            naming why): the same rewards and counts with two entries fewer for the env, the
            collector and a replay buffer to carry (about 100 Python calls each per batched step
            of a TorchRL collector: ``benchmarks/gym_shaping_overhead.py --calls``); ``"auto"``:
            ``"count"`` where it holds, else ``"full"`` (what a Gymnasium job uses).
            :attr:`state_entries` says which.

    A learned potential (a table over nodes ``0..K``) takes ordered or branching series; a
    partial order (``2**K`` abstract states) is refused.

    Examples:
        >>> from torchrl.envs import TransformedEnv, StepCounter
        >>> from srs_torchrl.envs import FourRoomsEnv
        >>> series = SubgoalSeries.ordered([[25, 62]])  # two hallways, in order
        >>> env = TransformedEnv(
        ...     FourRoomsEnv(batch_size=[8]),
        ...     SubgoalShaping(series, potential=CounterPotential(eta=0.01), gamma=0.99),
        ... )
        >>> td = env.rollout(5)
        >>> sorted(k for k in td["next"].keys() if k.startswith(("subgoal", "env_")))
        ['env_reward', 'subgoal_count', 'subgoal_node', 'subgoal_potential']
    """

    invertible = False

    def __init__(
        self,
        series: SubgoalSeries,
        achiever: Achiever | None = None,
        potential: Potential | None = None,
        gamma: float = 0.99,
        terminal_potential: str = "zero",
        in_key: NestedKey = "observation",
        reward_key: NestedKey = "reward",
        env_reward_key: NestedKey = "env_reward",
        count_key: NestedKey = "subgoal_count",
        node_key: NestedKey = "subgoal_node",
        potential_key: NestedKey = "subgoal_potential",
        terminated_key: NestedKey = "terminated",
        done_key: NestedKey = "done",
        state_entries: str = "full",
    ):
        if not isinstance(series, SubgoalSeries):
            raise ValueError(f"series must be a SubgoalSeries, got {type(series).__name__}")
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma={gamma} must be in [0, 1]")
        if terminal_potential not in TERMINAL_POTENTIALS:
            raise ValueError(f"terminal_potential={terminal_potential!r}: expected one of {TERMINAL_POTENTIALS}")
        for name, key in (("count_key", count_key), ("node_key", node_key), ("potential_key", potential_key),
                          ("env_reward_key", env_reward_key)):
            if not isinstance(key, (str, tuple)):
                raise ValueError(f"{name} must be a string or a tuple of strings, got {key!r}")
        if state_entries not in STATE_ENTRIES:
            raise ValueError(f"state_entries={state_entries!r}: expected one of {STATE_ENTRIES}")
        potential = CounterPotential(1.0) if potential is None else potential
        refusal = _count_state_refusal(potential, series.successors, series.requires)
        if state_entries == "count" and refusal is not None:
            raise ValueError(f"state_entries='count' keeps only {count_key!r}, but {refusal}: use state_entries='full'")
        count_only = state_entries == "count" or (state_entries == "auto" and refusal is None)
        super().__init__(
            in_keys=[in_key, reward_key],
            out_keys=[reward_key, env_reward_key, count_key] + ([] if count_only else [node_key, potential_key]),
        )
        self.achiever = ExactAchiever() if achiever is None else achiever
        self.potential = potential
        #: ``"full"`` or ``"count"``: the entries this transform keeps (``state_entries``, ``auto`` resolved).
        self.state_entries = "count" if count_only else "full"
        self.gamma = float(gamma)
        self.terminal_potential = terminal_potential
        self.in_key, self.reward_key, self.env_reward_key = in_key, reward_key, env_reward_key
        self.count_key, self.node_key, self.potential_key = count_key, node_key, potential_key
        self.terminated_key, self.done_key = terminated_key, done_key
        self.register_buffer("centres", series.centres.clone())
        self.register_buffer("successors", series.successors.clone())
        self.register_buffer("valid", series.valid.clone())
        self.register_buffer("labels", series.labels.clone())
        # None for ordered and branching series (no buffer: their state dicts are as before).
        self.register_buffer("requires", None if series.requires is None else series.requires.clone())
        self.max_node = series.max_node
        if series.is_partial_order and isinstance(self.potential, LearnedPotential):
            raise ValueError(
                "potential='learned' is a table over the nodes 0..K of an ordered (or branching) series; a partial "
                "order's abstract state is the set of subgoals achieved (2**K values): use the counter or naive "
                "potential, or SubgoalSeries.branching")

    # -- bookkeeping -----------------------------------------------------------------------
    @property
    def num_subgoals(self) -> int:
        return self.centres.shape[1]

    @property
    def reset_key(self) -> NestedKey:
        parent = self.parent
        # the first of the env's reset keys (sorted by depth: the root's, where the env has one)
        reset_keys = None if parent is None else parent.reset_keys
        if reset_keys:
            return reset_keys[0]
        return "_reset"

    def _flat(self, value: torch.Tensor, batch: torch.Size) -> torch.Tensor:
        n = batch.numel()
        if self.centres.shape[0] not in (1, n):
            raise ValueError(
                f"the transform holds {self.centres.shape[0]} subgoal series but the env batch {tuple(batch)} "
                f"has {n} envs: give one series per env or a single series for all"
            )
        return value.reshape(n, -1)

    def _hits(self, obs: torch.Tensor, batch: torch.Size) -> torch.Tensor:
        """``[n, K]`` which (real) subgoals ``obs`` achieves."""
        return self.achiever(self._flat(obs, batch), self.centres) & self.valid

    def _advance(self, obs: torch.Tensor, node: torch.Tensor, count: torch.Tensor, batch: torch.Size):
        """New node, count and on-subgoal flag after observing ``obs``; all flat ``[n]``."""
        return advance_subgoals(self._hits(obs, batch), node.reshape(-1), count.reshape(-1), self.successors,
                                self.requires)

    def lookup_tables(self, observations: torch.Tensor, batch: torch.Size) -> dict[str, torch.Tensor]:
        """The shaping rule of every env as lookup tables over a finite set of observations.

        For a domain with a few discrete states (four-rooms), the bookkeeping of a step is a
        function of (env, node, next observation) and the potential a function of (count,
        node, on_subgoal, advanced): tabulated once, by this transform's own rule
        (:func:`advance_subgoals` on the achiever's hits, the potential's ``forward``), a
        compiled per-env loop can apply them without a second copy of the rule.

        Args:
            observations: ``[S, ...]`` the observations (one per state; ``S`` = their number).
            batch: the env batch (the tables have one row per env, or one for all when every
                buffer of the series is shared).

        Returns:
            ``new_node`` and ``advanced`` ``[R, V, S]`` (from node ``v`` after observing state ``s``;
            ``V = max_node + 1``), ``on_subgoal`` ``[R, S]`` and ``potential`` ``[K + 1, V, 2, 2]``
            (float32: ``Phi(count, node, on_subgoal, advanced)``); ``R`` is 1 or ``batch.numel()``.

        Examples:
            >>> t = SubgoalShaping(SubgoalSeries.ordered([[1, 2]]), potential=CounterPotential(0.5))
            >>> tab = t.lookup_tables(torch.arange(4), torch.Size([3]))
            >>> tab["new_node"][0].tolist()  # node 0 moves to 1 on state 1; node 1 to 2 on state 2
            [[0, 1, 0, 0], [1, 1, 2, 1], [2, 2, 2, 2]]
            >>> tab["potential"][2, 2, 0, 1].item()  # two subgoals counted: 2 * eta
            1.0
        """
        n, num_states = batch.numel(), observations.shape[0]
        per_env = (any(b.shape[0] > 1 for b in (self.centres, self.valid, self.successors))
                   or (self.requires is not None and self.requires.shape[0] > 1)
                   or not isinstance(self.achiever, ExactAchiever))  # a radius or box may be per env
        rows = n if per_env else 1
        num_nodes = self.max_node + 1
        new_node = torch.empty(rows, num_nodes, num_states, dtype=torch.long)
        advanced = torch.empty(rows, num_nodes, num_states, dtype=torch.bool)
        on_subgoal = torch.empty(rows, num_states, dtype=torch.bool)
        size = torch.Size([n])
        for s in range(num_states):
            obs = observations[s].expand(n, *observations.shape[1:])
            for v in range(num_nodes):
                node = torch.full((n,), v, dtype=torch.long)
                count = torch.zeros(n, dtype=torch.long)
                nxt, new_count, on = self._advance(obs, node, count, size)
                new_node[:, v, s], advanced[:, v, s] = nxt[:rows], (new_count != count)[:rows]
            on_subgoal[:, s] = on[:rows]
        k = self.num_subgoals
        grid = torch.cartesian_prod(torch.arange(k + 1), torch.arange(num_nodes), torch.arange(2), torch.arange(2))
        potential = self.potential(grid[:, 0], grid[:, 1], grid[:, 2].bool(), grid[:, 3].bool())
        return {"new_node": new_node, "advanced": advanced, "on_subgoal": on_subgoal,
                "potential": potential.to(torch.float32).reshape(k + 1, num_nodes, 2, 2)}

    def initial_state(self, obs: torch.Tensor, batch: torch.Size):
        """Node, count and ``Phi`` of the history ``h0 = [obs]`` of a reset, each ``[*batch, 1]``.

        The bookkeeping advances once from the empty history (node and count 0) with the reset
        observation (so at most one subgoal counts at a reset, as on a step); ``Phi`` is the
        potential of the result (``advanced``: whether that subgoal counted). ``_reset`` and the
        fused engines call this.

        Examples:
            >>> t = SubgoalShaping(SubgoalSeries.ordered([[0, 1]]), potential=CounterPotential(0.5))
            >>> node, count, phi = t.initial_state(torch.tensor([0, 5]), torch.Size([2]))
            >>> node.flatten().tolist(), count.flatten().tolist(), phi.flatten().tolist()  # state 0 is subgoal 0
            ([1, 0], [1, 0], [0.5, 0.0])
        """
        shape = self._state_shape(batch)
        node, count, phi = initial_subgoal_state(self._hits(obs, batch), self.successors, self.requires,
                                                 self.potential)
        return node.reshape(shape), count.reshape(shape), phi.reshape(shape)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        shape = self._state_shape(tensordict_reset.batch_size)
        reset = tensordict.get(self.reset_key, default=None) if tensordict is not None else None
        # h0 = [s0]: the reset observation may achieve a subgoal (computed for every env, kept
        # only where an env is reset).
        node0, count0, phi0 = self.initial_state(tensordict_reset.get(self.in_key), tensordict_reset.batch_size)
        entries = ((self.count_key, torch.long, count0), (self.node_key, torch.long, node0),
                   (self.potential_key, torch.float32, phi0))
        for key, dtype, init in entries[:1] if self.state_entries == "count" else entries:
            value = None if tensordict is None else tensordict.get(key, default=None)
            if value is None or reset is None:
                value = init.to(dtype)
            else:
                value = torch.where(reset.reshape(shape), init.to(dtype), value.reshape(shape))
            tensordict_reset.set(key, value)
        self.potential.reset_segments(None if reset is None else reset.reshape(-1))
        return tensordict_reset

    def _state_shape(self, batch: torch.Size) -> torch.Size:
        return torch.Size((*batch, 1))

    #: The most entries of the step table (:meth:`_step_table`); a larger series steps by the general rule.
    MAX_TABLE_ENTRIES = 1 << 18
    #: The fixed potentials the step table holds (elementwise functions of their inputs).
    _TABLE_POTENTIALS = (CounterPotential, NaivePotential, NaiveTransitionPotential)

    def _step_table(self, n: int):
        """The bookkeeping and ``Phi'`` of a step as flat lookup tables, or None where the step
        takes the general rule (:func:`subgoal_step`).

        A step's ``(new_node, new_count, Phi')`` is a function of (env row, count, node, hit mask)
        for an acyclic series (the count stays within ``0..K``) and a fixed, elementwise potential:
        tabulated here by :func:`advance_subgoals` and the potential's ``forward`` themselves (so
        the values are theirs), a step is a few tensor ops (``_step``). Cached; built again when
        the series' buffers, the potential, its ``eta`` or the batch change.
        """
        cache = self.__dict__.get("_table_cache")
        if cache is not None and cache.fresh(n):
            return cache.table
        self._check_state_entries()
        pot = self.potential
        if not pot.stationary:  # a learned potential changes as it trains
            return None
        self._flat(torch.empty(n, 0), torch.Size([n]))  # the error for a series count that fits no batch
        succ, req, valid, achiever = self.successors, self.requires, self.valid, self.achiever
        table = self._build_step_table(n, succ, req, valid, pot)
        self.__dict__["_table_cache"] = _TableCache(n, table, pot, achiever, (succ, req, valid, self.centres))
        return table

    # The cached step table (_step_table) holds the tensors and modules it was built from, and checks
    # per step only what can change without passing through this module: a buffer edited in place
    # (its version counter), the potential's eta, the achiever's half-widths and indices. Replacing an
    # attribute or buffer (``__setattr__``, ``register_buffer``, ``load_state_dict(assign=True)``) or
    # converting the module (``.to``, ``.double``: ``_apply``, as TorchRL's VecNorm overrides it) drops
    # the table. (Reading seven module attributes per step to compare them cost ~15 us of a ~100 us step.)
    def __setattr__(self, name, value):
        self.__dict__.pop("_table_cache", None)
        super().__setattr__(name, value)

    def register_buffer(self, name, tensor, persistent=True):
        self.__dict__.pop("_table_cache", None)
        super().register_buffer(name, tensor, persistent)

    def _apply(self, *args, **kwargs):
        self.__dict__.pop("_table_cache", None)
        return super()._apply(*args, **kwargs)

    def _check_state_entries(self) -> None:
        """With ``state_entries="count"``, the potential and the series must still allow it (a potential
        or series replaced after construction would otherwise read a wrong node or ``Phi``)."""
        if self.state_entries == "count":
            refusal = _count_state_refusal(self.potential, self.successors, self.requires)
            if refusal is not None:
                raise RuntimeError(f"this SubgoalShaping keeps only {self.count_key!r} (state_entries='count'), but "
                                   f"{refusal}: build it with state_entries='full'")

    def _carried_state(self, tensordict: TensorDictBase):
        """``(node, count, Phi)`` of the history before a step, from ``tensordict`` (``None`` for a
        missing entry): kept entries, or, with ``state_entries="count"``, the count's node and ``Phi``."""
        count = tensordict.get(self.count_key, None)
        if self.state_entries == "full":
            return tensordict.get(self.node_key, None), count, tensordict.get(self.potential_key, None)
        if count is None:
            return None, None, None
        return count, count, self._phi_of_count(count, self.potential)

    @staticmethod
    def _phi_of_count(count: torch.Tensor, potential: Potential) -> torch.Tensor:
        """``Phi`` of histories of ``count`` subgoals on an ordered series (node = count), float32, as the
        full state stores it (``state_entries="count"``: the general path and the step table's column)."""
        return potential(count, count, None, None).reshape(count.shape).to(torch.float32)

    def _set_state(self, next_tensordict: TensorDictBase, node, count, phi) -> None:
        next_tensordict.set(self.count_key, count)
        if self.state_entries == "full":
            next_tensordict.set(self.node_key, node)
            next_tensordict.set(self.potential_key, phi)

    def _build_step_table(self, n, succ, req, valid, pot):
        if type(pot) not in self._TABLE_POTENTIALS or succ.device.type != "cpu":
            return None
        k, num_nodes = self.num_subgoals, self.max_node + 1
        masks = 1 << k
        if req is None and num_nodes != succ.shape[-1]:
            return None
        # one table row per env only where the series' graphs differ between envs
        graph = torch.cat([succ.reshape(succ.shape[0], -1).long()]
                          + ([] if req is None else [req.reshape(req.shape[0], -1)]), -1)
        rows = 1 if graph.shape[0] == 1 or bool((graph == graph[:1]).all()) else graph.shape[0]
        if rows * (k + 1) * num_nodes * masks > self.MAX_TABLE_ENTRIES or (rows != 1 and rows != n):
            return None
        if req is None and _has_cycle(succ[:rows]):
            return None  # a cyclic path: the count may pass K (the tables' range)
        grid = torch.cartesian_prod(torch.arange(k + 1), torch.arange(num_nodes), torch.arange(masks))
        count, node, mask = grid[:, 0], grid[:, 1], grid[:, 2]
        hits = ((mask.unsqueeze(-1) >> torch.arange(k)) & 1).bool()
        new_node, new_count, phi = [], [], []
        for r in range(rows):
            nn_, nc, on = advance_subgoals(hits, node, count, succ[r:r + 1],
                                           None if req is None else req[r:r + 1])
            # (a count of K + 1 here comes from a state of count K that may not advance: unreachable)
            new_node.append(nn_)
            new_count.append(nc)
            phi.append(pot(nc, nn_, on, nc != count).reshape(nc.shape))
        phi = torch.cat(phi)
        if phi.dtype != torch.float32:
            return None
        table = {
            "new_node": torch.cat(new_node), "new_count": torch.cat(new_count), "phi": phi,
            "bits": 1 << torch.arange(k, dtype=torch.long), "nodes": num_nodes, "masks": masks,
            "row_offset": None if rows == 1 else torch.arange(n).reshape(n, 1) * ((k + 1) * num_nodes * masks),
            "all_valid": bool(valid.all()), "entries": (k + 1) * num_nodes * masks, "num_subgoals": k,
        }
        if self.state_entries == "count":  # Phi of each count 0..K (the node is the count), [K + 1, 1]
            table["phi_of_count"] = self._phi_of_count(torch.arange(k + 1).reshape(k + 1, 1), pot)
        table["kernel"] = self._kernel_inputs(table, rows, valid, n)
        return table

    def _kernel_inputs(self, table, rows, valid, n):
        """The numpy arguments of :func:`table_step_kernel`, or None for an achiever it does not
        compute (its rule in the kernel: :class:`ExactAchiever` and :class:`BoxAchiever` only)."""
        a, centres = self.achiever, self.centres
        if not numba_available() or type(a) not in (ExactAchiever, BoxAchiever) or centres.device.type != "cpu":
            return None
        if centres.dtype not in (torch.float32, torch.float64):
            return None
        box = type(a) is BoxAchiever
        if box:
            hw = a.half_widths.to(centres.dtype)
            try:
                hw = torch.broadcast_to(hw, torch.broadcast_shapes(hw.shape, centres.shape[1:]) if hw.ndim < 3
                                        else torch.broadcast_shapes(hw.shape, (hw.shape[0], *centres.shape[1:])))
            except RuntimeError:
                return None
            if hw.ndim == 2:
                hw = hw.unsqueeze(0)
            if hw.ndim != 3 or hw.shape[0] not in (1, n):
                return None  # the torch achiever raises its own error
            hw = hw.contiguous().numpy()
        else:
            hw = np.zeros((1, 1, 1), dtype=centres.numpy().dtype)
        return {"box": box, "centres": centres.contiguous().numpy(), "half_widths": hw,
                "valid": valid.reshape(valid.shape[0], -1).contiguous().numpy(),
                "new_node": table["new_node"].numpy(), "new_count": table["new_count"].numpy(),
                "phi": table["phi"].numpy(), "row_entries": 0 if rows == 1 else table["entries"],
                "indices": a.indices, "cols": {}, "dtype": centres.dtype}

    def _kernel_step(self, table, obs, node, count, phi, terminated, reward, by_count=False):
        """``(new_node, new_count, Phi', shaped reward)`` by :func:`table_step_kernel`, or None
        where its inputs are not of the dtypes it reproduces exactly (``by_count``: ``phi`` is
        ``Phi`` of each count, ``state_entries="count"``)."""
        kern = table["kernel"]
        n = obs.shape[0]
        if reward.dtype != torch.float32 or reward.shape != node.shape or obs.device.type != "cpu":
            return None
        if obs.dim() != 2:
            obs = obs.reshape(n, -1)
        if obs.dtype != kern["dtype"]:
            obs = obs.to(kern["dtype"])  # the achiever's x.to(centres.dtype)
        cols = kern["cols"].get(obs.shape[1])
        if cols is None:
            width = obs.shape[1]
            picked = list(range(width)) if kern["indices"] is None else [i % width for i in kern["indices"]]
            if len(picked) != kern["centres"].shape[-1] or (
                    kern["indices"] is not None and not all(-width <= i < width for i in kern["indices"])):
                return None  # the torch achiever raises its own error
            cols = kern["cols"][width] = np.asarray(picked, dtype=np.int64)
        if not obs.is_contiguous():
            obs = obs.contiguous()
        # four fresh numpy arrays, handed to torch without a copy (cheaper per step than torch.empty and
        # views of one buffer: a few microseconds each, and each output a separate contiguous tensor)
        new_node, new_count = np.empty((n, 1), dtype=np.int64), np.empty((n, 1), dtype=np.int64)
        phi_next, shaped = np.empty((n, 1), dtype=np.float32), np.empty((n, 1), dtype=np.float32)
        ok = table_step_kernel(obs.numpy(), cols, kern["box"], kern["centres"], kern["half_widths"], kern["valid"],
                               node.numpy(), count.numpy(), phi.numpy(), terminated.numpy(), reward.numpy(),
                               kern["new_node"], kern["new_count"], kern["phi"], kern["row_entries"],
                               table["nodes"], table["masks"], table["num_subgoals"], self.gamma,
                               self.terminal_potential == "zero", by_count, new_node, new_count, phi_next, shaped)
        if not ok:
            return None  # a state outside the tables: the general rule (and its errors)
        new_node, new_count = torch.from_numpy(new_node), torch.from_numpy(new_count)
        phi_next, shaped = torch.from_numpy(phi_next), torch.from_numpy(shaped)
        return new_node, new_count, phi_next, shaped

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        batch = next_tensordict.batch_size
        n = batch.numel()
        table = self._step_table(n)
        if table is None or len(batch) != 1:
            return self._step_general(tensordict, next_tensordict)
        # The same rule as _step_general, by the tables: the hit mask, one index, three lookups, the term.
        count = tensordict.get(self.count_key, None)
        by_count = self.state_entries == "count"
        if by_count:  # the node is the count; Phi is read at the count from Phi of each count, [K + 1, 1]
            node, phi = count, table["phi_of_count"]
        else:
            node, phi = tensordict.get(self.node_key, None), tensordict.get(self.potential_key, None)
        terminated, reward, obs = (next_tensordict.get(key, None)
                                   for key in (self.terminated_key, self.reward_key, self.in_key))
        shape = (n, 1)
        if (node is None or count is None or phi is None or terminated is None or reward is None or obs is None
                or node.shape != shape or count.shape != shape or (phi.shape != shape and not by_count)
                or terminated.shape != shape or node.dtype != torch.long or count.dtype != torch.long
                or phi.dtype != torch.float32 or terminated.dtype != torch.bool or node.device.type != "cpu"):
            return self._step_general(tensordict, next_tensordict)
        out = None if table["kernel"] is None else self._kernel_step(table, obs, node, count, phi, terminated, reward,
                                                                      by_count)
        if out is not None:
            new_node, new_count, phi_next, shaped = out
        elif table["kernel"] is not None:
            return self._step_general(tensordict, next_tensordict)
        else:
            hits = self.achiever(obs.reshape(n, -1), self.centres)
            if not table["all_valid"]:
                hits = hits & self.valid
            if bool(((count < 0) | (count > table["num_subgoals"]) | (node < 0) | (node >= table["nodes"])).any()):
                return self._step_general(tensordict, next_tensordict)  # a state outside the tables
            if by_count:
                phi = phi.reshape(-1)[count]
            index = torch.add(node, count, alpha=table["nodes"])  # (count, node, mask) row-major
            index = torch.add((hits * table["bits"]).sum(-1, keepdim=True), index, alpha=table["masks"])
            if table["row_offset"] is not None:
                index = index + table["row_offset"]
            new_node, new_count = table["new_node"][index], table["new_count"][index]
            phi_next = table["phi"][index]
            shaping = shaping_term(phi, phi_next, terminated, self.gamma, self.terminal_potential)
            if shaping.shape != reward.shape:
                shaping = shaping.reshape(reward.shape)
            shaped = reward + shaping.to(reward.dtype)
        next_tensordict.set(self.env_reward_key, reward)
        next_tensordict.set(self.reward_key, shaped)
        self._set_state(next_tensordict, new_node, new_count, phi_next)
        return next_tensordict

    def _step_general(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        batch = next_tensordict.batch_size
        shape = self._state_shape(batch)
        self._check_state_entries()
        node, count, phi = self._carried_state(tensordict)
        if node is None or count is None or phi is None:
            missing = [k for k, v in ((self.count_key, count), (self.node_key, node), (self.potential_key, phi))
                       if v is None]
            raise KeyError(f"SubgoalShaping's state {missing} is missing from the step's tensordict: reset the env "
                           "through the TransformedEnv that holds the transform")
        terminated = next_tensordict.get(self.terminated_key)
        done = next_tensordict.get(self.done_key, default=terminated)
        reward = next_tensordict.get(self.reward_key)
        new_node, new_count, phi_next, shaping = subgoal_step(
            self._hits(next_tensordict.get(self.in_key), batch), node.reshape(-1), count.reshape(-1), phi.reshape(-1),
            reward.reshape(-1), terminated.reshape(-1), done.reshape(-1), self.successors, self.requires,
            self.potential, self.gamma, self.terminal_potential)
        new_node, new_count, phi_next = new_node.reshape(shape), new_count.reshape(shape), phi_next.reshape(shape)
        shaping = shaping.reshape(reward.shape)
        next_tensordict.set(self.env_reward_key, reward)
        next_tensordict.set(self.reward_key, reward + shaping.to(reward.dtype))
        self._set_state(next_tensordict, new_node, new_count, phi_next)
        return next_tensordict

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        raise RuntimeError(
            "SubgoalShaping needs the env's step/reset sequence to track subgoal progress; "
            "use it inside a TransformedEnv, not on a stored tensordict."
        )

    # -- specs -----------------------------------------------------------------------------
    def _state_specs(self, batch: torch.Size, device) -> Composite:
        shape = self._state_shape(batch)
        k = self.num_subgoals
        specs = {self.count_key: Bounded(0, k, shape=shape, dtype=torch.int64, device=device)}
        if self.state_entries == "full":
            # K for a path, 2**K - 1 (every subgoal achieved) for a partial order's bitmask.
            specs[self.node_key] = Bounded(0, self.max_node, shape=shape, dtype=torch.int64, device=device)
            specs[self.potential_key] = Unbounded(shape=shape, dtype=torch.float32, device=device)
        return Composite(specs, shape=batch, device=device)

    def _check_observation(self, observation_spec: Composite) -> None:
        """Subgoals must match the observation's dims and lie inside its space."""
        if self.in_key not in observation_spec.keys(True):
            raise ValueError(f"in_key={self.in_key!r} is not an observation of the env: {list(observation_spec.keys(True))}")
        spec = observation_spec[self.in_key]
        batch = observation_spec.shape
        event = spec.shape[len(batch):]
        obs_dim = int(torch.Size(event).numel()) if len(event) else 1
        d = self.achiever.state_dim(obs_dim)
        if d != self.centres.shape[-1]:
            raise ValueError(
                f"subgoals have {self.centres.shape[-1]} dims but the achiever compares {d} observation dims "
                f"of {self.in_key!r} (shape {tuple(event)}): mismatched dims"
            )
        centres = self.centres[self.valid]  # [M, d]
        if isinstance(spec, Categorical):
            n = spec.space.n
            bad = centres[(centres < 0) | (centres >= n) | (centres != centres.round())]
            if bad.numel():
                raise ValueError(
                    f"subgoal state {bad[0].item():g} is outside the env's state space: expected an integer in 0..{n - 1}"
                )
        elif isinstance(spec, Bounded):
            low = spec.space.low.reshape(*spec.space.low.shape[: len(batch)], -1)
            high = spec.space.high.reshape(*spec.space.high.shape[: len(batch)], -1)
            low = low.reshape(-1, low.shape[-1])[0].to(centres.dtype)
            high = high.reshape(-1, high.shape[-1])[0].to(centres.dtype)
            if self.achiever.indices is not None:
                low, high = low[self.achiever.indices], high[self.achiever.indices]
            outside = ((centres < low) | (centres > high)).any(-1)
            if outside.any():
                raise ValueError(
                    f"subgoal {centres[outside][0].tolist()} is outside the observation bounds "
                    f"[{low.tolist()}, {high.tolist()}] of {self.in_key!r}"
                )

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        self._check_observation(observation_spec)
        observation_spec.update(self._state_specs(observation_spec.shape, observation_spec.device))
        return observation_spec

    def transform_reward_spec(self, reward_spec: Composite) -> Composite:
        reward_spec[self.env_reward_key] = reward_spec[self.reward_key].clone()
        return reward_spec

    def transform_input_spec(self, input_spec: Composite) -> Composite:
        state_spec = input_spec["full_state_spec"]
        if state_spec is None:
            state_spec = Composite(shape=input_spec.shape, device=input_spec.device)
        state_spec.update(self._state_specs(input_spec.shape, input_spec.device))
        input_spec["full_state_spec"] = state_spec
        return input_spec
