"""From a config to objects: the batched env with its shaping, and the learner."""
from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import torch
from omegaconf import DictConfig
from torchrl.envs import Compose, EnvBase, RewardSum, StepCounter, TransformedEnv

from srs_torchrl.envs import STANDARD_MAPS, PinballMap
from srs_torchrl.envs.pinball_subgoals import subgoals_free
from srs_torchrl.shaping import SubgoalSeries, SubgoalShaping, make_achiever, make_potential
from srs_torchrl.shaping.sources import (
    STATE_COLUMNS, paper_subgoal_file, random_points_series, random_series, read_subgoal_csv, reachable_states,
)

__all__ = ["Experiment", "build_experiment", "build_series", "build_base_env", "pinball_map"]

log = logging.getLogger(__name__)


@dataclass
class Experiment:
    """Everything a training loop needs, built from one config."""

    env: EnvBase
    policy: torch.nn.Module
    loss: torch.nn.Module
    optimizer: torch.optim.Optimizer
    series_labels: torch.Tensor  # [n_envs] series label per env (-1: no shaping)
    series: SubgoalSeries | None
    spec: object = None  # the domain's frozen spec (FourRoomsSpec, PinballSpec): what the engines read


def build_base_env(env_cfg: DictConfig, batch_size: int, device: str, seed: int) -> EnvBase:
    """The batched base env of an episode-budget domain (its registry entry builds it)."""
    from srs_torchrl.training.domains import domain_for

    return domain_for(env_cfg).env(env_cfg, batch_size, device, seed)


def pinball_map(name: str) -> PinballMap:
    """``env.map``: a standard map name or the path of a map file in the usual pinball format."""
    if name in STANDARD_MAPS:
        return PinballMap.standard(name)
    path = Path(name)
    if not path.is_file():
        raise ValueError(f"env.map={name!r}: neither a standard map {list(STANDARD_MAPS)} nor an existing map file")
    try:
        return PinballMap.from_file(path)
    except ValueError as e:
        raise ValueError(f"env.map={name!r}: bad pinball map file: {e}") from None


def check_pinball_subgoals(series: SubgoalSeries, pmap: PinballMap, source: str, strict: bool = True) -> None:
    """Every subgoal centre must lie in free space: within the walls and inside no obstacle.

    ``strict=False`` logs a warning instead of raising: the paper's shipped random series have
    three centres inside obstacles of the simple map (series 2 subgoal 1, series 6 subgoal 1,
    series 8 subgoal 2). They are the data the paper ran on, so they are kept as they are. The
    ball centre reaches such a circle only where it sticks out of the obstacle by more than the
    ball radius: the first one (0.006 inside) is achievable, the other two (0.035 and 0.025
    inside, circles of radius 0.04, ball radius 0.02) practically never, so series 6 and 8 shape
    at most up to that subgoal.
    """
    free = subgoals_free(pmap, series.centres.double()) | ~series.valid  # the centres (radius 0)
    if bool(free.all()):
        return
    bad = [(int(series.labels[n]), k + 1, series.centres[n, k].tolist()) for n, k in (~free).nonzero().tolist()]
    where = ", ".join(f"subgoal {k} of series {label} at ({xy[0]:.4g}, {xy[1]:.4g})" for label, k, xy in bad)
    msg = (f"{source}: {where} {'is' if len(bad) == 1 else 'are'} inside an obstacle or outside the walls of "
           f"pinball map {pmap.source}: expected subgoal centres in free space")
    if strict:
        raise ValueError(msg)
    log.warning("%s (kept: this is the paper's shipped data)", msg)


def build_series(cfg: DictConfig, probe_env: EnvBase) -> tuple[SubgoalSeries, dict]:
    """The subgoal series a shaping config names: the paper's files, a CSV path, or fresh random ones."""
    sh, domain = cfg.shaping, cfg.env.name
    columns = STATE_COLUMNS.get(domain)
    extra = ("radius",) if domain == "pinball" else ()
    if sh.subgoals == "generate":
        seed = cfg.seed if sh.generate_seed is None else sh.generate_seed
        if domain == "fourrooms":
            cands = reachable_states(probe_env.table.cpu(), probe_env.start)
            cands = cands[(cands != probe_env.start) & (cands != probe_env.goal)]
            return random_series(cands, sh.generate_series, sh.generate_length, seed), {}
        if domain == "pinball":
            # Centres uniform over free space, at least a subgoal radius from every wall and
            # obstacle, so that the whole circle is free; the radius is the target's (as in the paper).
            pmap = probe_env.map
            radius = float(cfg.env.achiever.radius or pmap.target_radius)
            series = random_points_series(lambda xy: pmap.is_free(xy, margin=radius), sh.generate_series,
                                          sh.generate_length, seed)
            return series, {"radius": torch.full((series.num_series, series.num_subgoals), radius)}
        raise ValueError(f"shaping.subgoals=generate is not available for env {domain!r}")
    if columns is None:
        raise ValueError(f"env {domain!r} has no subgoal CSV schema")
    shipped = sh.subgoals in ("human", "random")
    path = paper_subgoal_file(domain, sh.subgoals) if shipped else sh.subgoals
    series, extras = read_subgoal_csv(path, columns, extra)
    if domain == "pinball":
        check_pinball_subgoals(series, probe_env.map, f"shaping.subgoals={sh.subgoals}", strict=not shipped)
        bad = (extras["radius"] <= 0) & series.valid
        if bool(bad.any()):
            n, k = bad.nonzero()[0].tolist()
            raise ValueError(f"shaping.subgoals={sh.subgoals}: subgoal {k + 1} of series {int(series.labels[n])} has "
                             f"radius {extras['radius'][n, k].item():g}: expected a radius > 0")
        # Padding slots of shorter series are never achieved; give them a valid radius.
        extras["radius"] = torch.where(series.valid, extras["radius"], torch.ones_like(extras["radius"]))
    return series, extras


def build_experiment(cfg: DictConfig) -> Experiment:
    """The experiment of a config: the learner's registry entry (:mod:`srs_torchrl.training.domains`)
    builds the whole off-policy one (``agent=ddpg``), or the spec from which this function builds
    the batched env with its shaping, and the learner's modules."""
    from srs_torchrl.training.domains import learner_for

    learner = learner_for(cfg)
    if learner.experiment is not None:
        return learner.experiment(cfg)
    device = cfg.device
    sh = cfg.shaping
    shaped = sh.potential != "none"
    if sh.name != "none" and not shaped:
        raise ValueError(f"shaping={sh.name!r} has potential=none: set shaping.potential to counter, naive or "
                         f"learned")
    series, labels, extra = None, None, {}
    if shaped:
        probe = build_base_env(cfg.env, 1, "cpu", cfg.seed)
        series, extra = build_series(cfg, probe)
        series = series.repeat(cfg.runs)
        labels = series.labels
    n_envs = cfg.runs if series is None else series.num_series
    if labels is None:
        labels = torch.full((n_envs,), -1, dtype=torch.long)
    spec = learner.spec(cfg, n_envs)  # every number the modules and the kernels take
    base = build_base_env(cfg.env, n_envs, device, cfg.seed)
    transforms = [StepCounter(max_steps=spec.max_steps)]
    reward_keys = ["reward"]
    if shaped:
        a = cfg.env.achiever
        radius = a.radius
        if a.kind == "radius" and radius is None and "radius" in extra:
            radius = extra["radius"].repeat_interleave(cfg.runs, 0)
        achiever = make_achiever(a.kind, radius=radius, half_widths=a.half_widths, indices=a.indices)
        transforms.append(
            SubgoalShaping(
                series.to(device), achiever=achiever,
                # learned: one value table per env (every env is an independent run here)
                potential=make_potential(spec.shaping.potential, spec.shaping.eta, num_subgoals=series.num_subgoals,
                                         groups=n_envs, lr=sh.learned_lr, init=sh.learned_init,
                                         variant=spec.shaping.variant),
                gamma=spec.shaping.gamma, terminal_potential=spec.shaping.terminal_potential,
            )
        )
        reward_keys.append("env_reward")
    transforms.append(RewardSum(in_keys=reward_keys))
    env = TransformedEnv(base, Compose(*transforms))
    env.observation_spec  # compose the specs now: bad subgoals fail here, before any training
    policy, loss, optimizer = learner.build(spec, env)
    return Experiment(env, policy, loss, optimizer, labels, series, spec)
