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
from omegaconf import DictConfig
from torchrl.envs import Compose, RewardSum, StepCounter, TransformedEnv
from torchrl.objectives import SoftUpdate, ValueEstimators

from srs_torchrl.agents.ddpg import BaselinesDDPGLoss, ObservationNormalizer, ddpg_actor, ddpg_critic, \
    exploration_policy
from srs_torchrl.shaping import BoxAchiever, SubgoalShaping, make_potential
from srs_torchrl.shaping.box_subgoals import BoxSubgoals, paper_box_subgoal_file, random_box_subgoals, \
    read_box_subgoals
from srs_torchrl.training.offpolicy import OffPolicyExperiment
from srs_torchrl.training.replay import make_replay_buffer

__all__ = ["build_box_subgoals", "build_fetch_experiment", "clip_range", "describe_box_subgoals", "FETCH_OBS_DIMS"]

log = logging.getLogger(__name__)

#: Observation sizes of the single-goal tasks (the ``observation`` entry alone).
FETCH_OBS_DIMS = {"FetchPickAndPlace-v4": 25, "FetchPush-v4": 25, "FetchSlide-v4": 25, "FetchReach-v4": 10}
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
    from srs_torchrl.envs.fetch import fetch_task_seed, make_fetch_batch

    ec, ag, sh = cfg.env, cfg.agent, cfg.shaping
    if ag.name != "ddpg":
        raise ValueError(f"env={ec.name!r} is learned by agent=ddpg, got agent.name={ag.name!r}")
    if cfg.runs < 1 or ec.workers < 1 or ec.max_steps < 1:
        raise ValueError(f"runs={cfg.runs}, env.workers={ec.workers} and env.max_steps={ec.max_steps} must be >= 1")
    obs_dim = FETCH_OBS_DIMS.get(ec.gym_id)
    shaped = sh.potential != "none"
    if sh.name != "none" and not shaped:
        raise ValueError(f"shaping={sh.name!r} has potential=none: set shaping.potential to counter, naive or learned")
    box = None
    if shaped:
        if obs_dim is None:
            raise ValueError(f"env.gym_id={ec.gym_id!r}: subgoals need a known observation size {FETCH_OBS_DIMS}")
        box = build_box_subgoals(cfg, obs_dim)
    learnings = cfg.runs if box is None else box.series.num_series
    labels = torch.full((learnings,), -1, dtype=torch.long) if box is None else box.series.labels.clone()
    w = ec.workers
    if ec.goal not in ("multi", "single"):
        raise ValueError(f"env.goal={ec.goal!r}: expected multi or single")
    multi = ec.goal == "multi"
    if ag.her != "none" and not multi:
        raise ValueError(f"agent.her={ag.her!r} relabels goals: it needs env.goal=multi (the single-goal task "
                         f"does not observe its goal); use agent.her=none with env.goal=single")
    seeds = [fetch_task_seed(cfg.seed, r) for r in range(learnings)]
    base = make_fetch_batch(ec.gym_id, seeds, w, max_steps=ec.max_steps, parallel=ec.parallel, seed=cfg.seed,
                            fix_goal=ec.fix_goal, fix_object=ec.fix_object, device=cfg.device,
                            mp_start_method=ec.mp_start_method, goal=ec.goal)
    transforms = [StepCounter(max_steps=ec.max_steps)]
    reward_keys = ["reward"]
    shaping = potential = None
    if shaped:
        k = box.series.num_subgoals
        if sh.potential not in ("counter", "naive", "learned"):
            raise ValueError(f"shaping.potential={sh.potential!r}: expected none, counter, naive or learned")
        # learned: one value table per learning, shared by its workers
        potential = make_potential(sh.potential, sh.eta, num_subgoals=k, groups=learnings, lr=sh.learned_lr,
                                   init=sh.learned_init)
        per_env = box.repeat(w)
        shaping = SubgoalShaping(per_env.series.to(cfg.device),
                                 achiever=BoxAchiever(per_env.half_widths.to(cfg.device), indices=box.indices),
                                 potential=potential, gamma=ag.gamma, terminal_potential=sh.terminal_potential)
        transforms.append(shaping)
        reward_keys.append("env_reward")
    transforms.append(RewardSum(in_keys=reward_keys))
    env = TransformedEnv(base, Compose(*transforms))
    obs_spec = env.observation_spec["observation"]
    dim = obs_spec.shape[-1]
    if obs_dim is not None and dim != obs_dim:
        raise ValueError(f"{ec.gym_id} observation has {dim} dims, expected {obs_dim}")
    obs_keys = ("observation", "desired_goal") if multi else ("observation",)
    if multi:
        dim += env.observation_spec["desired_goal"].shape[-1]
    action_dim = env.action_spec.shape[-1]
    hidden = [int(ag.hidden)] * int(ag.layers)
    actor = ddpg_actor(learnings, dim, action_dim, hidden, ag.max_u).to(cfg.device)
    critic = ddpg_critic(learnings, dim, action_dim, hidden, ag.max_u).to(cfg.device)
    normalizer = ObservationNormalizer(learnings, dim, ag.norm_eps, ag.norm_clip, ag.clip_obs).to(cfg.device)
    explore, _ = exploration_policy(normalizer, actor, env.action_spec, ag.noise_eps, ag.random_eps, ag.max_u,
                                    obs_keys=obs_keys)
    loss = BaselinesDDPGLoss(actor, critic, action_l2=ag.action_l2, max_u=ag.max_u,
                             clip_range=clip_range(ag.gamma, potential, ag.clip_return))
    loss.make_value_estimator(ValueEstimators.TD0, gamma=ag.gamma)
    for key in ("actor_lr", "critic_lr"):
        if not float(ag[key]) > 0:
            raise ValueError(f"agent.{key}={ag[key]} must be > 0")
    if not 0.0 <= ag.polyak < 1.0:
        raise ValueError(f"agent.polyak={ag.polyak} must be in [0, 1)")
    actor_opt = torch.optim.Adam(loss.actor_network_params.values(True, True), lr=ag.actor_lr)
    critic_opt = torch.optim.Adam(loss.value_network_params.values(True, True), lr=ag.critic_lr)
    updater = SoftUpdate(loss, eps=ag.polyak)
    if ag.her == "none":
        buffer = make_replay_buffer(ag.buffer_size, ag.batch_size)
    else:
        from srs_torchrl.training.replay import make_hindsight_buffer

        buffer = make_hindsight_buffer(ag, learnings, ec.gym_id, ec.max_steps)
    return OffPolicyExperiment(env, learnings, w, ec.max_steps, explore, normalizer, loss, actor_opt, critic_opt,
                               updater, buffer, labels, None if box is None else box.series, shaping,
                               None if box is None else describe_box_subgoals(box, seeds), obs_keys=obs_keys,
                               reseed=cfg.seed if multi else None, norm_goals=ag.norm_goals)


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
