"""From a config to objects: the batched env with its shaping, and the learner."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from omegaconf import DictConfig
from torchrl.envs import Compose, EnvBase, RewardSum, StepCounter, TransformedEnv

from srs_torchrl.agents import QTable, SARSALoss, boltzmann_actor
from srs_torchrl.envs import FOURROOMS_LAYOUT, FourRoomsEnv
from srs_torchrl.shaping import SubgoalSeries, SubgoalShaping, make_achiever, make_potential
from srs_torchrl.shaping.sources import STATE_COLUMNS, paper_subgoal_file, random_series, read_subgoal_csv, reachable_states

__all__ = ["Experiment", "build_experiment", "build_series", "build_base_env"]


@dataclass
class Experiment:
    """Everything a training loop needs, built from one config."""

    env: EnvBase
    policy: torch.nn.Module
    loss: torch.nn.Module
    optimizer: torch.optim.Optimizer
    series_labels: torch.Tensor  # [n_envs] series label per env (-1: no shaping)
    series: SubgoalSeries | None


def build_base_env(env_cfg: DictConfig, batch_size: int, device: str, seed: int) -> EnvBase:
    if env_cfg.name == "fourrooms":
        layout = FOURROOMS_LAYOUT
        if env_cfg.layout is not None:
            path = Path(env_cfg.layout)
            if not path.is_file():
                raise ValueError(f"env.layout={env_cfg.layout!r}: no such file")
            layout = path.read_text()
        env = FourRoomsEnv(
            batch_size=[batch_size], layout=layout, start=env_cfg.start, goal=env_cfg.goal, slip=env_cfg.slip,
            slip_mode=env_cfg.slip_mode, goal_reward=env_cfg.goal_reward, device=device,
        )
        env.set_seed(seed)
        return env
    raise ValueError(f"env.name={env_cfg.name!r}: no such domain (available: fourrooms)")


def build_series(cfg: DictConfig, probe_env: EnvBase) -> tuple[SubgoalSeries, dict]:
    """The subgoal series a shaping config names: the paper's files, a CSV path, or fresh random ones."""
    sh, domain = cfg.shaping, cfg.env.name
    columns = STATE_COLUMNS.get(domain)
    extra = ("radius",) if domain == "pinball" else ()
    if sh.subgoals in ("human", "random"):
        return read_subgoal_csv(paper_subgoal_file(domain, sh.subgoals), columns, extra)
    if sh.subgoals == "generate":
        seed = cfg.seed if sh.generate_seed is None else sh.generate_seed
        if domain == "fourrooms":
            cands = reachable_states(probe_env.table.cpu(), probe_env.start)
            cands = cands[(cands != probe_env.start) & (cands != probe_env.goal)]
            return random_series(cands, sh.generate_series, sh.generate_length, seed), {}
        raise ValueError(f"shaping.subgoals=generate is not available for env {domain!r}")
    if columns is None:
        raise ValueError(f"env {domain!r} has no subgoal CSV schema")
    return read_subgoal_csv(sh.subgoals, columns, extra)


def build_experiment(cfg: DictConfig) -> Experiment:
    device = cfg.device
    sh = cfg.shaping
    shaped = sh.potential != "none"
    if sh.name != "none" and not shaped:
        raise ValueError(f"shaping={sh.name!r} has potential=none: set shaping.potential to counter or naive")
    series, labels, extra = None, None, {}
    if shaped:
        probe = build_base_env(cfg.env, 1, "cpu", cfg.seed)
        series, extra = build_series(cfg, probe)
        series = series.repeat(cfg.runs)
        labels = series.labels
    n_envs = cfg.runs if series is None else series.num_series
    if labels is None:
        labels = torch.full((n_envs,), -1, dtype=torch.long)
    base = build_base_env(cfg.env, n_envs, device, cfg.seed)
    transforms = [StepCounter(max_steps=cfg.env.max_steps)]
    reward_keys = ["reward"]
    if shaped:
        a = cfg.env.achiever
        radius = a.radius
        if a.kind == "radius" and radius is None and "radius" in extra:
            radius = extra["radius"].repeat_interleave(cfg.runs, 0)
        achiever = make_achiever(a.kind, radius=radius, half_widths=a.half_widths, indices=a.indices)
        transforms.append(
            SubgoalShaping(
                series.to(device), achiever=achiever, potential=make_potential(sh.potential, sh.eta),
                gamma=cfg.agent.gamma, terminal_potential=sh.terminal_potential,
            )
        )
        reward_keys.append("env_reward")
    transforms.append(RewardSum(in_keys=reward_keys))
    env = TransformedEnv(base, Compose(*transforms))
    env.observation_spec  # compose the specs now: bad subgoals fail here, before any training
    policy, loss, optimizer = build_learner(cfg, env, n_envs)
    return Experiment(env, policy, loss, optimizer, labels, series)


def build_learner(cfg: DictConfig, env: EnvBase, n_envs: int):
    ag = cfg.agent
    for key in ("lr", "gamma"):
        value = float(ag[key])
        if not (value == value and abs(value) != float("inf")) or value < 0:
            raise ValueError(f"agent.{key}={value} must be finite and >= 0")
    if ag.name == "sarsa":
        base = env.base_env
        qtable = QTable(n_envs, base.n_states, base.n_actions, init=ag.init).to(cfg.device)
        policy = boltzmann_actor(qtable, ag.temperature, env.action_spec)
        loss = SARSALoss(qtable, target=ag.target, temperature=ag.temperature)
        loss.make_value_estimator(gamma=ag.gamma)
        optimizer = torch.optim.SGD(qtable.parameters(), lr=ag.lr)
        return policy, loss, optimizer
    raise ValueError(f"agent.name={ag.name!r}: no such learner (available: sarsa)")
