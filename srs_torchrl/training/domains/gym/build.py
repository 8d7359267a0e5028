"""From a config to a Gymnasium experiment: the spec, the learnings' subgoal series and the learner
class, every input checked (the env id, the learner against the action space, the subgoals against
the observation) on a one-copy probe env before any output is written."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from omegaconf import DictConfig, OmegaConf

from srs_torchrl.shaping import Achiever, SubgoalSeries, SubgoalShaping, make_potential
from srs_torchrl.shaping.subgoal_file import SubgoalFile
from srs_torchrl.training.domains.gym.env import check_gym_id, make_gym_env, make_one
from srs_torchrl.training.domains.gym.learners import LEARNER_CLASSES
from srs_torchrl.training.domains.gym.spec import GymSpec, gym_spec
from srs_torchrl.training.domains.gym.subgoals import gym_subgoals

__all__ = ["GymExperiment", "build_gym_experiment"]


@dataclass
class GymExperiment:
    """What the Gymnasium trainer needs: the spec, the learner class, each learning's series.

    Examples:
        >>> # build_gym_experiment(cfg) for cfg = python -m srs_torchrl.train env=gym env.id=CartPole-v1 agent=dqn ...
    """

    spec: GymSpec
    learner_cls: type
    series_labels: torch.Tensor  # [learnings]: the series label of each learning (-1: no shaping)
    series: SubgoalSeries | None = None  # [learnings] one row per learning
    achiever: Achiever | None = None
    shaping_cfg: dict | None = None  # potential, eta, terminal_potential, variant, learned_lr, learned_init
    subgoals: SubgoalFile | None = None  # the file's subgoals, one row per learning (predicates: the flags)

    @property
    def shaped(self) -> bool:
        return self.series is not None

    def shaping_for(self, run: int) -> SubgoalShaping | None:
        """A fresh ``SubgoalShaping`` for learning ``run``: its series on each of its env copies."""
        if self.series is None:
            return None
        n, sh = self.spec.num_envs, self.shaping_cfg
        s, sl = self.series, slice(run, run + 1)
        row = SubgoalSeries(s.centres[sl], s.successors[sl], s.labels[sl],
                            None if s.requires is None else s.requires[sl]).repeat(n)
        achiever = self.achiever.rows(torch.full((n,), run, dtype=torch.long))
        in_key = "observation" if self.subgoals is None else self.subgoals.tensordict_key
        potential = make_potential(sh["potential"], sh["eta"], num_subgoals=row.num_subgoals, groups=1,
                                   lr=sh["learned_lr"], init=sh["learned_init"], variant=sh["variant"])
        # "auto": the counter potential on ordered series keeps only subgoal_count (the trainer reads
        # nothing else), two entries fewer per step for the env, the collector and the replay buffer
        return SubgoalShaping(row, achiever=achiever, potential=potential, gamma=self.spec.gamma,
                              terminal_potential=sh["terminal_potential"], in_key=in_key, state_entries="auto")


def build_gym_experiment(cfg: DictConfig) -> GymExperiment:
    """The registry's ``Learner.experiment`` for ``agent=dqn|ppo|sac`` on ``env=gym``."""
    if cfg.env.name != "gym":
        raise ValueError(f"agent={cfg.agent.name} learns Gymnasium tasks (env=gym env.id=...), "
                         f"got env={cfg.env.name!r}")
    if OmegaConf.is_missing(cfg.env, "id"):
        raise ValueError("env=gym needs the Gymnasium id: env.id=<id> (e.g. env.id=CartPole-v1)")
    check_gym_id(str(cfg.env.id), tuple(cfg.env.imports))
    sh = cfg.shaping
    shaped = sh.potential != "none"
    if sh.name != "none" and not shaped:
        raise ValueError(f"shaping={sh.name!r} has potential=none: set shaping.potential to counter, naive or learned")
    series = achiever = subgoals = None
    learnings = int(cfg.runs)
    if shaped:
        one = make_one(gym_spec(cfg, 1))
        try:
            subgoals = gym_subgoals(cfg, one.observation_space).repeat(cfg.runs)  # each series cfg.runs times
        finally:
            one.close()
        series, achiever = subgoals.series, subgoals.achiever
        learnings = series.num_series
    labels = torch.full((learnings,), -1, dtype=torch.long) if series is None else series.labels.clone()
    spec = gym_spec(cfg, learnings)
    x = GymExperiment(spec, LEARNER_CLASSES[cfg.agent.name], labels, series, achiever,
                      dict(potential=sh.potential, eta=sh.eta, terminal_potential=sh.terminal_potential,
                           variant=sh.variant, learned_lr=sh.learned_lr, learned_init=sh.learned_init), subgoals)
    # A one-copy probe: the learner must fit the action space, the subgoals the observation.
    probe_spec = GymSpec(**{**spec.__dict__, "num_envs": 1})
    probe = make_gym_env(probe_spec, spec.seed, GymExperiment(probe_spec, x.learner_cls, labels, series, achiever,
                                                              x.shaping_cfg, subgoals).shaping_for(0), subgoals)
    try:
        x.learner_cls(spec.agent, probe, spec.gamma)
    finally:
        probe.close()
    return x
