"""From a config to the off-policy experiment: Fetch envs (multi- or single-goal), box subgoals, DDPG
(with hindsight replay: ``agent.her``).

Layout of the batch: ``R`` learnings (``runs`` per subgoal series; RSRS: one fresh random
series per run) x ``W`` env workers (``env.workers``), run-major: env ``b`` is worker ``b % W``
of learning ``b // W``. All workers of a learning share its task (goal and object start, drawn
from ``fetch_task_seed(seed, learning)``: the same learning index gets the same task under
every method, so methods compare on the same tasks), its subgoal series, its networks, its
normaliser, its replay rows and its learned potential. With ``env.goal=multi`` the env draws a
goal every episode (the task seed then plays no part) and the networks see
``[observation, desired_goal]``.
"""
from __future__ import annotations

import logging

import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.envs import Compose, RewardSum, StepCounter, TransformedEnv
from torchrl.objectives import SoftUpdate, ValueEstimators

from srs_torchrl.agents.ddpg import BaselinesDDPGLoss, ObservationNormalizer, ddpg_actor, ddpg_critic, \
    exploration_policy
from srs_torchrl.shaping import BoxAchiever, SubgoalShaping, make_potential
from srs_torchrl.shaping.box_subgoals import BoxSubgoals, paper_box_subgoal_file, random_box_subgoals, \
    read_box_subgoals
from srs_torchrl.training.domains.fetch.spec import FETCH_OBS_DIMS, ddpg_spec
from srs_torchrl.training.offpolicy import OffPolicyExperiment
from srs_torchrl.training.replay import make_replay_buffer

__all__ = ["build_box_subgoals", "build_fetch_experiment", "clip_range", "describe_box_subgoals", "FETCH_OBS_DIMS"]

log = logging.getLogger(__name__)

REWARD_RANGE = (-1.0, 0.0)  # -1 per step, 0 on success


def build_box_subgoals(cfg: DictConfig, obs_dim: int) -> BoxSubgoals:
    """The subgoal series ``shaping.subgoals`` names, one row per learning.

    ``human``: the participants' file (every participant gave the same series), repeated
    ``runs`` times; a ``.json`` path: a file in that schema, each series ``runs`` times;
    ``random``: one random series per run, shaped like the human series, with targets drawn
    uniformly within the range the observation takes (RSRS); ``generate``:
    ``shaping.generate_series`` random series, each ``runs`` times.
    """
    sh, ec = cfg.shaping, cfg.env
    margin = ec.subgoal_margin
    source = sh.subgoals
    if source in ("human", "random", "generate"):
        if ec.name != "pickplace":
            raise ValueError(f"env={ec.name!r} has no shipped subgoals: give shaping.subgoals=<file.json> "
                             f"(or use shaping=none)")
        human = read_box_subgoals(paper_box_subgoal_file("pickplace"), obs_dim, margin)
    else:
        human = read_box_subgoals(source, obs_dim, margin)
    if source not in ("random", "generate"):
        return human.repeat(cfg.runs)
    from srs_torchrl.envs.fetch import observation_ranges

    seed = cfg.seed if sh.generate_seed is None else sh.generate_seed
    low, high = observation_ranges(ec.gym_id, episodes=ec.range_episodes, seed=seed, max_steps=ec.max_steps)
    if source == "random":
        return random_box_subgoals(human, low, high, n_series=cfg.runs, seed=seed)
    return random_box_subgoals(human, low, high, n_series=sh.generate_series, seed=seed).repeat(cfg.runs)


def clip_range(gamma: float, potential, enabled: bool) -> tuple[float, float] | None:
    """Baselines' target clipping ``[-1 / (1 - gamma), 0]`` (``clip_return``, ``clip_pos_returns``),
    shifted by the potential's range: a shaped value is ``Q - Phi(s)`` (Ng et al. 1999), so the
    clip stays valid under shaping: ``[low - max Phi, high - min Phi]``."""
    if not enabled:
        return None
    if not 0.0 <= gamma < 1.0:
        raise ValueError(f"agent.clip_return needs gamma < 1, got {gamma}")
    low, high = REWARD_RANGE[0] / (1.0 - gamma), 0.0
    if potential is None:
        return low, high
    p_lo, p_hi = potential.bounds(REWARD_RANGE, gamma)
    return low - p_hi, high - p_lo


def build_fetch_experiment(cfg: DictConfig) -> OffPolicyExperiment:
    """The off-policy experiment of a Fetch config, its modules built from :func:`ddpg_spec` (checked first)."""
    from srs_torchrl.envs.fetch import fetch_task_seed, make_fetch_batch

    spec = ddpg_spec(cfg)
    ec, sh = cfg.env, cfg.shaping
    box = None if spec.shaping is None else build_box_subgoals(cfg, spec.obs_dim)
    learnings = spec.runs if box is None else box.series.num_series
    labels = torch.full((learnings,), -1, dtype=torch.long) if box is None else box.series.labels.clone()
    w = spec.workers
    seeds = [fetch_task_seed(cfg.seed, r) for r in range(learnings)]
    base = make_fetch_batch(spec.gym_id, seeds, w, max_steps=spec.max_steps, parallel=ec.parallel, seed=cfg.seed,
                            fix_goal=ec.fix_goal, fix_object=ec.fix_object, device=spec.device,
                            mp_start_method=ec.mp_start_method, goal=ec.goal, serial_env=ec.serial_env)
    transforms = [StepCounter(max_steps=spec.max_steps)]
    reward_keys = ["reward"]
    shaping = potential = None
    if box is not None:
        # learned: one value table per learning, shared by its workers
        potential = make_potential(spec.shaping.potential, spec.shaping.eta, num_subgoals=box.series.num_subgoals,
                                   groups=learnings, lr=sh.learned_lr, init=sh.learned_init,
                                   variant=spec.shaping.variant)
        per_env = box.repeat(w)
        shaping = SubgoalShaping(per_env.series.to(spec.device),
                                 achiever=BoxAchiever(per_env.half_widths.to(spec.device), indices=box.indices),
                                 potential=potential, gamma=spec.shaping.gamma,
                                 terminal_potential=spec.shaping.terminal_potential)
        transforms.append(shaping)
        reward_keys.append("env_reward")
    transforms.append(RewardSum(in_keys=reward_keys))
    env = TransformedEnv(base, Compose(*transforms))
    dim = env.observation_spec["observation"].shape[-1]
    if spec.obs_dim is not None and dim != spec.obs_dim:
        raise ValueError(f"{spec.gym_id} observation has {dim} dims, expected {spec.obs_dim}")
    obs_keys = ("observation", "desired_goal") if spec.multi_goal else ("observation",)
    if spec.multi_goal:
        dim += env.observation_spec["desired_goal"].shape[-1]
    action_dim = env.action_spec.shape[-1]
    hidden = list(spec.hidden)
    actor = ddpg_actor(learnings, dim, action_dim, hidden, spec.max_u).to(spec.device)
    critic = ddpg_critic(learnings, dim, action_dim, hidden, spec.max_u).to(spec.device)
    normalizer = ObservationNormalizer(learnings, dim, spec.norm_eps, spec.norm_clip, spec.clip_obs).to(spec.device)
    explore, _ = exploration_policy(normalizer, actor, env.action_spec, spec.noise_eps, spec.random_eps, spec.max_u,
                                    obs_keys=obs_keys)
    loss = BaselinesDDPGLoss(actor, critic, action_l2=spec.action_l2, max_u=spec.max_u,
                             clip_range=clip_range(spec.gamma, potential, spec.clip_return))
    loss.make_value_estimator(ValueEstimators.TD0, gamma=spec.gamma)
    actor_opt = torch.optim.Adam(loss.actor_network_params.values(True, True), lr=spec.actor_lr)
    critic_opt = torch.optim.Adam(loss.value_network_params.values(True, True), lr=spec.critic_lr)
    updater = SoftUpdate(loss, eps=spec.polyak)
    if spec.her == "none":
        buffer = make_replay_buffer(spec.buffer_size, spec.batch_size)
    else:
        from srs_torchrl.training.replay import make_hindsight_buffer

        buffer = make_hindsight_buffer(spec, learnings)
    return OffPolicyExperiment(env, learnings, w, spec.max_steps, explore, normalizer, loss, actor_opt, critic_opt,
                               updater, buffer, labels, None if box is None else box.series, shaping,
                               None if box is None else describe_box_subgoals(box, seeds), obs_keys=obs_keys,
                               reseed=cfg.seed if spec.multi_goal else None, spec=spec, norm_goals=spec.norm_goals,
                               rollouts=spec.rollouts, actor_seed=int(cfg.seed),
                               config=OmegaConf.to_container(cfg, resolve=True) if spec.rollouts == "async" else None)


def describe_box_subgoals(box: BoxSubgoals, task_seeds: list[int]) -> dict:
    """The subgoals of every run as plain data: indices, then per run its targets and half-widths."""
    runs = []
    for r in range(box.series.num_series):
        k = int(box.series.lengths[r])
        subgoals = []
        for j in range(k):
            listed = torch.isfinite(box.half_widths[r, j])
            subgoals.append({
                "name": box.names[r][j],
                "indices": [i for i, on in zip(box.indices, listed.tolist()) if on],
                "target": box.series.centres[r, j][listed].tolist(),
                "half_width": box.half_widths[r, j][listed].tolist(),
            })
        runs.append({"run": r, "series": int(box.series.labels[r]), "task_seed": task_seeds[r], "subgoals": subgoals})
    return {"indices": box.indices, "runs": runs}
