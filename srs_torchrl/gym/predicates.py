"""``SubgoalPredicates``: named predicates of the env evaluated into a flag vector in ``info``."""
from __future__ import annotations

from collections.abc import Callable, Sequence

import gymnasium as gym
import numpy as np

from srs_torchrl.shaping.subgoal_file import FLAGS_KEY

__all__ = ["SubgoalPredicates"]


class SubgoalPredicates(gym.Wrapper):
    """Puts ``[p(env, obs, info) for p in predicates]`` in ``info[info_key]`` after every reset and step.

    Subgoals that are not regions of the observation ("has the key", "door open") are
    predicates over the env's state. This wrapper evaluates them on the env it wraps, so that
    the flags travel with the transition: TorchRL's ``GymWrapper`` reads them into the
    tensordict with ``set_info_dict_reader`` (``SubgoalFile.info_reader``), and a
    :class:`~srs_torchrl.shaping.achievers.FlagAchiever` inside the unchanged
    :class:`~srs_torchrl.shaping.SubgoalShaping` (or :class:`SubgoalShapingWrapper`) turns
    them into subgoal hits. Put it inside any wrapper that changes the observation (an image
    wrapper), so that predicates see the env's own.

    Args:
        env: the Gymnasium env.
        predicates: callables ``(env, obs, info) -> bool`` (the ``Predicate`` objects of a
            subgoal file, or plain functions); ``env`` is the wrapped env.
        info_key: the ``info`` key of the ``[len(predicates)]`` bool vector.

    Examples:
        >>> env = SubgoalPredicates(gym.make("CartPole-v1"), [lambda env, obs, info: obs[0] > 0])
        >>> obs, info = env.reset(seed=0)
        >>> info["subgoal_flags"].dtype, info["subgoal_flags"].shape
        (dtype('bool'), (1,))
    """

    def __init__(self, env: gym.Env, predicates: Sequence[Callable], info_key: str = FLAGS_KEY):
        super().__init__(env)
        self.predicates = list(predicates)
        if not self.predicates:
            raise ValueError("no predicates given: name at least one")
        bad = [i for i, p in enumerate(self.predicates) if not callable(p)]
        if bad:
            raise ValueError(f"predicates {bad} are not callable: expected functions (env, obs, info) -> bool")
        if not isinstance(info_key, str) or not info_key:
            raise ValueError(f"info_key={info_key!r}: expected a non-empty string")
        self.info_key = info_key

    def flags(self, obs, info) -> np.ndarray:
        """The predicates' values for ``obs`` and ``info``, a bool ``[len(predicates)]`` array."""
        return np.fromiter((bool(p(self.env, obs, info)) for p in self.predicates), dtype=bool,
                           count=len(self.predicates))

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        info = dict(info)
        info[self.info_key] = self.flags(obs, info)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info = dict(info)
        info[self.info_key] = self.flags(obs, info)
        return obs, reward, terminated, truncated, info
