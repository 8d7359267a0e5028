"""The frozen spec of a Gymnasium job: every number its env, learner and trainer are built from."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from omegaconf import DictConfig, OmegaConf

__all__ = ["GymSpec", "gym_spec", "run_seed"]

VECTORS = ("sync", "async")


def run_seed(seed: int, run: int) -> int:
    """The seed of learning ``run`` of a job seeded ``seed`` (its env copies, networks and draws).

    Examples:
        >>> run_seed(0, 1) != run_seed(0, 2) != run_seed(1, 1)
        True
    """
    return int(np.random.SeedSequence([int(seed), int(run)]).generate_state(1)[0] % 2**31)


@dataclass(frozen=True)
class GymSpec:
    """What a Gymnasium job is: the env (id, kwargs, wrappers, copies), the budget and the learner.

    Examples:
        >>> s = GymSpec(id="CartPole-v1", num_envs=2, episodes=5, learnings=3, gamma=0.99, agent={"name": "dqn"})
        >>> s.id, s.learnings, s.vector
        ('CartPole-v1', 3, 'sync')
    """

    id: str
    num_envs: int
    episodes: int
    learnings: int  # independent learnings (runs x subgoal series)
    gamma: float
    agent: dict  # the agent config as plain data (its schema checked it)
    kwargs: dict = field(default_factory=dict)
    imports: tuple = ()
    wrappers: tuple = ()
    vector: str = "sync"
    max_steps: int | None = None
    obs_scale: float | None = None
    seed: int = 0
    device: str = "cpu"


def gym_spec(cfg: DictConfig, learnings: int) -> GymSpec:
    """The spec of ``cfg`` (``env=gym``) for ``learnings`` independent learnings; checks each value."""
    ec, ag = cfg.env, cfg.agent
    if cfg.episodes is None or int(cfg.episodes) < 1:
        raise ValueError(f"episodes={cfg.episodes}: expected an integer >= 1")
    if int(ec.num_envs) < 1:
        raise ValueError(f"env.num_envs={ec.num_envs}: expected an integer >= 1")
    if ec.vector not in VECTORS:
        raise ValueError(f"env.vector={ec.vector!r}: expected one of {VECTORS}")
    if ec.max_steps is not None and int(ec.max_steps) < 1:
        raise ValueError(f"env.max_steps={ec.max_steps}: expected an integer >= 1 or null (the env's own limit)")
    if not 0.0 <= float(ag.gamma) <= 1.0:
        raise ValueError(f"agent.gamma={ag.gamma}: expected a discount in [0, 1]")
    for w in ec.wrappers:
        if ":" not in str(w):
            raise ValueError(f"env.wrappers: {w!r} is not 'module:Class' (e.g. minigrid.wrappers:ImgObsWrapper)")
    return GymSpec(
        id=str(ec.id), num_envs=int(ec.num_envs), episodes=int(cfg.episodes), learnings=int(learnings),
        gamma=float(ag.gamma), agent=OmegaConf.to_container(ag, resolve=True),
        kwargs=OmegaConf.to_container(ec.kwargs, resolve=True), imports=tuple(ec.imports),
        wrappers=tuple(ec.wrappers), vector=str(ec.vector),
        max_steps=None if ec.max_steps is None else int(ec.max_steps),
        obs_scale=None if ec.obs_scale is None else float(ec.obs_scale), seed=int(cfg.seed), device=str(cfg.device),
    )
