"""``SubgoalShapingWrapper``: subgoal-based potential shaping as a Gymnasium wrapper.

The rules are those of :class:`~srs_torchrl.shaping.transform.SubgoalShaping`, imported, not
copied: :func:`~srs_torchrl.shaping.transform.initial_subgoal_state` at a reset and
:func:`~srs_torchrl.shaping.transform.subgoal_step` on a step (the advance of the subgoal
series, the potential, the shaping term and its terminal convention). The wrapper only moves
one env's observations into tensors and the results into ``info``.
"""
from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from srs_torchrl.shaping.achievers import Achiever, ExactAchiever
from srs_torchrl.shaping.learned_potential import LearnedPotential
from srs_torchrl.shaping.potentials import CounterPotential, Potential
from srs_torchrl.shaping.series import SubgoalSeries
from srs_torchrl.shaping.subgoal_file import load_subgoal_file
from srs_torchrl.shaping.transform import TERMINAL_POTENTIALS, initial_subgoal_state, subgoal_step

__all__ = ["SubgoalShapingWrapper"]


class SubgoalShapingWrapper(gym.Wrapper):
    """Adds ``gamma * Phi(h') - Phi(h)`` to the reward of a Gymnasium env (one env, one series).

    The same shaping as :class:`~srs_torchrl.shaping.SubgoalShaping` gives a TorchRL env, for
    learners of other frameworks (Stable-Baselines3, CleanRL): per episode the wrapper keeps
    the abstract state of the series and the count of subgoals achieved in order, and the
    potential ``Phi`` of the history. On ``terminated`` the next potential is 0 (under the
    default ``terminal_potential="zero"``); ``truncated`` keeps it, as a time limit is not a
    termination. A reset restarts from the history of the reset observation (a subgoal that
    the start state achieves counts there).

    ``info`` gets, on reset and step, ``env_reward`` (the env's own reward; step only),
    ``subgoal_count``, ``subgoal_node``, ``subgoal_potential`` and ``shaping`` (the term added;
    step only); the keys are arguments.

    Args:
        env: the Gymnasium env.
        series: the subgoal series; with several, ``series_index`` picks this env's.
        achiever: when an observation achieves a subgoal (default :class:`ExactAchiever`).
        potential: a :class:`Potential` (default ``CounterPotential(eta=1.0)``).
        gamma: the learner's discount factor (the shaping is policy invariant for it).
        terminal_potential: ``"zero"`` or ``"authors"`` (never zeroed).
        in_key: what the achiever reads: None, the observation (flattened); a key, that entry
            of a dict observation, else of ``info`` (the flags of
            :class:`~srs_torchrl.gym.SubgoalPredicates`).
        series_index: the series of ``series`` this env follows (with ``N`` envs of a vector
            env and ``N`` series, give env ``i`` the series ``i`` in its factory).

    Examples:
        >>> env = gym.make("FrozenLake-v1", is_slippery=False)
        >>> env = SubgoalShapingWrapper(env, SubgoalSeries.ordered([[1, 2]]), potential=CounterPotential(0.5),
        ...                             gamma=0.9)
        >>> obs, info = env.reset(seed=0)
        >>> obs, reward, terminated, truncated, info = env.step(2)  # right: state 1, the first subgoal
        >>> reward, info["subgoal_count"], info["env_reward"]  # 0.9 * 0.5 - 0
        (0.44999998807907104, 1, 0)
    """

    def __init__(
        self,
        env: gym.Env,
        series: SubgoalSeries,
        achiever: Achiever | None = None,
        potential: Potential | None = None,
        gamma: float = 0.99,
        terminal_potential: str = "zero",
        in_key: str | None = None,
        series_index: int = 0,
        env_reward_key: str = "env_reward",
        count_key: str = "subgoal_count",
        node_key: str = "subgoal_node",
        potential_key: str = "subgoal_potential",
        shaping_key: str = "shaping",
    ):
        super().__init__(env)
        if not isinstance(series, SubgoalSeries):
            raise ValueError(f"series must be a SubgoalSeries, got {type(series).__name__}")
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma={gamma} must be in [0, 1]")
        if terminal_potential not in TERMINAL_POTENTIALS:
            raise ValueError(f"terminal_potential={terminal_potential!r}: expected one of {TERMINAL_POTENTIALS}")
        if not 0 <= series_index < series.num_series:
            raise ValueError(f"series_index={series_index}: the series has {series.num_series} rows "
                             f"(0..{series.num_series - 1})")
        achiever = ExactAchiever() if achiever is None else achiever
        potential = CounterPotential(1.0) if potential is None else potential
        if isinstance(potential, LearnedPotential):
            if potential.groups != 1:
                raise ValueError(f"a learned potential of {potential.groups} groups: one env needs one group")
            if series.is_partial_order:
                raise ValueError("potential='learned' is a table over the nodes of an ordered or branching series, "
                                 "not over a partial order's sets of subgoals")
        row = torch.tensor([series_index])
        self.centres = series.centres[row]
        self.successors = series.successors[row]
        self.valid = series.valid[row]
        self.requires = None if series.requires is None else series.requires[row]
        self.label = int(series.labels[series_index])
        self.achiever = achiever.rows(row) if series.num_series > 1 else achiever
        self.potential = potential
        self.gamma = float(gamma)
        self.terminal_potential = terminal_potential
        self.in_key = in_key
        self.env_reward_key, self.count_key, self.node_key = env_reward_key, count_key, node_key
        self.potential_key, self.shaping_key = potential_key, shaping_key
        self._checked = False
        self._state = None  # (node, count, phi), each [1]; None before the first reset

    @classmethod
    def from_file(cls, env: gym.Env, path: str | Path, potential: Potential | None = None, gamma: float = 0.99,
                  series_index: int = 0, **kwargs) -> SubgoalShapingWrapper:
        """The wrapper of a subgoal file (:func:`~srs_torchrl.shaping.subgoal_file.load_subgoal_file`),
        checked against ``env.observation_space``; predicates get a
        :class:`~srs_torchrl.gym.SubgoalPredicates` under the shaping.

        Examples:
            >>> import os, tempfile
            >>> with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
            ...     _ = f.write("subgoals:\\n  - {kind: box, indices: [0], low: [-0.6], high: [0.6]}\\n")
            >>> env = SubgoalShapingWrapper.from_file(gym.make("MountainCar-v0"), f.name, CounterPotential(1.0))
            >>> os.unlink(f.name)
            >>> obs, info = env.reset(seed=0)  # the start position lies in [-0.6, -0.4]
            >>> info["subgoal_count"]
            1
        """
        sf = load_subgoal_file(path, env.observation_space)
        return cls(sf.wrap_predicates(env), sf.series, sf.achiever, potential, gamma, in_key=sf.in_key,
                   series_index=series_index, **kwargs)

    # -- the shaping state -------------------------------------------------------------------
    @property
    def subgoal_count(self) -> int:
        """Subgoals achieved in order so far in this episode."""
        self._need_reset()
        return int(self._state[1][0])

    def _need_reset(self):
        if self._state is None:
            raise RuntimeError("SubgoalShapingWrapper: call reset() before step() (the shaping needs the history)")

    def _read(self, obs, info) -> torch.Tensor:
        if self.in_key is None:
            if isinstance(obs, dict):
                raise ValueError(f"the observation is a dict {list(obs)}: name the entry the subgoals read with in_key")
            x = obs
        elif isinstance(obs, dict) and self.in_key in obs:
            x = obs[self.in_key]
        elif self.in_key in info:
            x = info[self.in_key]
        else:
            where = f"observation entries {list(obs)} or " if isinstance(obs, dict) else ""
            raise KeyError(f"in_key={self.in_key!r} is neither in the {where}info keys {list(info)}: for predicate "
                           f"flags, wrap the env in SubgoalPredicates first")
        x = torch.as_tensor(np.asarray(x)).reshape(1, -1)
        if not self._checked:
            d = self.achiever.state_dim(x.shape[1])
            if d != self.centres.shape[-1]:
                raise ValueError(f"subgoals have {self.centres.shape[-1]} dims but the achiever compares {d} dims of "
                                 f"the observation ({x.shape[1]} values): mismatched dims")
            self._checked = True
        return x

    def _hits(self, obs, info) -> torch.Tensor:
        return self.achiever(self._read(obs, info), self.centres) & self.valid

    def _annotate(self, info: dict) -> dict:
        node, count, phi = self._state
        info = dict(info)
        info[self.count_key] = int(count[0])
        info[self.node_key] = int(node[0])
        info[self.potential_key] = float(phi[0])
        return info

    # -- gymnasium ---------------------------------------------------------------------------
    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._state = initial_subgoal_state(self._hits(obs, info), self.successors, self.requires, self.potential)
        self.potential.reset_segments(None)
        return obs, self._annotate(info)

    def step(self, action):
        self._need_reset()
        obs, reward, terminated, truncated, info = self.env.step(action)
        node, count, phi = self._state
        term_t = torch.tensor([bool(terminated)])
        done_t = torch.tensor([bool(terminated or truncated)])
        new_node, new_count, phi_next, term = subgoal_step(
            self._hits(obs, info), node, count, phi, torch.tensor([float(reward)], dtype=torch.float32), term_t, done_t,
            self.successors, self.requires, self.potential, self.gamma, self.terminal_potential)
        self._state = (new_node, new_count, phi_next)
        info = self._annotate(info)
        info[self.env_reward_key] = reward
        info[self.shaping_key] = float(term[0])
        return obs, float(reward) + float(term[0]), terminated, truncated, info
