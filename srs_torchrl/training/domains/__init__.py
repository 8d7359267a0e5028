"""The registry of domains and learners: the one place where a config's env and learner are
looked up, and so where a job's kind (episode- or epoch-budget), its spec, its modules and its
fused engine are decided. Adding a domain is one folder beside these and one :data:`DOMAINS`
entry; adding a learner, one :data:`LEARNERS` entry.

Examples:
    >>> sorted(LEARNERS), LEARNERS["ddpg"].job
    (['actor_critic', 'ddpg', 'dqn', 'ppo', 'sac', 'sarsa'], 'epochs')
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from omegaconf import DictConfig

from srs_torchrl.training.domains.fetch.build import build_fetch_experiment
from srs_torchrl.training.domains.fourrooms.build import build_sarsa
from srs_torchrl.training.domains.fourrooms.engine import FusedSARSAEngine
from srs_torchrl.training.domains.fourrooms.env import build_fourrooms_env
from srs_torchrl.training.domains.fourrooms.spec import fourrooms_spec
from srs_torchrl.training.domains.gym.build import build_gym_experiment
from srs_torchrl.training.domains.gym.env import build_gym_base_env
from srs_torchrl.training.domains.pinball.build import build_actor_critic
from srs_torchrl.training.domains.pinball.engine import FusedActorCriticEngine
from srs_torchrl.training.domains.pinball.env import build_pinball_env
from srs_torchrl.training.domains.pinball.spec import pinball_spec

__all__ = ["DOMAINS", "LEARNERS", "Domain", "Learner", "domain_for", "learner_for"]


@dataclass(frozen=True)
class Learner:
    """How a learner is built and trained.

    Attributes:
        job: ``episodes`` (an episode budget, on-policy engines), ``epochs`` (the off-policy trainer) or
            ``gym`` (a Gymnasium task's learnings, ``domains/gym/job.py``).
        spec: ``(cfg, n_envs) -> spec``, the frozen spec its modules and kernels are built from.
        build: ``(spec, env) -> (policy, loss, optimizer)``, its TorchRL modules.
        fused: its fused engine class (its ``unsupported(experiment)`` says when it cannot run a
            job), or None.
        experiment: ``(cfg) -> experiment`` for a learner that builds its whole experiment (DDPG on Fetch).
    """

    job: str
    spec: Callable | None = None
    build: Callable | None = None
    fused: type | None = None
    experiment: Callable | None = None


@dataclass(frozen=True)
class Domain:
    """An episode-budget domain: ``env(env_cfg, batch_size, device, seed)`` builds its batched base env."""

    env: Callable


#: Learners by ``agent.name``.
LEARNERS: dict[str, Learner] = {
    "sarsa": Learner("episodes", fourrooms_spec, build_sarsa, FusedSARSAEngine),
    "actor_critic": Learner("episodes", pinball_spec, build_actor_critic, FusedActorCriticEngine),
    "ddpg": Learner("epochs", experiment=build_fetch_experiment),
    # TorchRL's own losses on any Gymnasium task (env=gym): domains/gym/learners
    "dqn": Learner("gym", experiment=build_gym_experiment),
    "ppo": Learner("gym", experiment=build_gym_experiment),
    "sac": Learner("gym", experiment=build_gym_experiment),
}
#: Episode-budget domains by ``env.name`` (the Fetch tasks come with ``agent=ddpg``).
DOMAINS: dict[str, Domain] = {"fourrooms": Domain(build_fourrooms_env), "pinball": Domain(build_pinball_env),
                              "gym": Domain(build_gym_base_env)}


def learner_for(cfg: DictConfig) -> Learner:
    name = cfg.agent.name
    if name not in LEARNERS:
        raise ValueError(f"agent.name={name!r}: no such learner (available: {', '.join(sorted(LEARNERS))})")
    return LEARNERS[name]


def domain_for(env_cfg: DictConfig) -> Domain:
    if env_cfg.name not in DOMAINS:
        raise ValueError(f"env.name={env_cfg.name!r}: no such domain (available: {', '.join(DOMAINS)}; "
                         f"pickplace and fetchreach with agent=ddpg)")
    return DOMAINS[env_cfg.name]
