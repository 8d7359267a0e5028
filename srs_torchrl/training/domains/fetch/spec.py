"""The Fetch DDPG job as data: one frozen spec built (and checked) from the config, read by the
builder of the TorchRL modules and by the off-policy trainer alike (nothing is read back out of a
module or an optimizer)."""
from __future__ import annotations

from dataclasses import dataclass

from omegaconf import DictConfig

from srs_torchrl.training.domains.checks import ShapingSpec, shaping_spec
from srs_torchrl.training.rollout_actor import ROLLOUT_MODES

__all__ = ["DDPGSpec", "ddpg_spec", "FETCH_OBS_DIMS"]

#: Observation sizes of the single-goal tasks (the ``observation`` entry alone).
FETCH_OBS_DIMS = {"FetchPickAndPlace-v4": 25, "FetchPush-v4": 25, "FetchSlide-v4": 25, "FetchReach-v4": 10}


@dataclass(frozen=True)
class DDPGSpec:
    """DDPG (+ HER) on a Fetch task: the batch, the env, the learner's numbers and the loop's counts.

    Examples:
        >>> from hydra import compose, initialize_config_dir
        >>> from srs_torchrl.config import register_configs
        >>> from srs_torchrl.config_dir import CONF_DIR
        >>> register_configs()
        >>> with initialize_config_dir(CONF_DIR, version_base="1.3"):
        ...     cfg = compose("config", overrides=["env=fetchreach", "runs=2", "env.workers=1"])
        >>> spec = ddpg_spec(cfg)
        >>> spec.runs, spec.workers, spec.gamma, spec.her, spec.shaping is None
        (2, 1, 0.98, 'future', True)
    """

    runs: int  # learnings before the subgoal series (the builder makes runs x series learnings)
    workers: int  # env workers per learning
    max_steps: int  # episode length (a truncation)
    gym_id: str
    multi_goal: bool  # env.goal=multi: a goal every episode, observed
    obs_dim: int | None  # FETCH_OBS_DIMS (None: an unknown task, which cannot take subgoals)
    her: str  # none | future | final | episode
    replay_k: int
    gamma: float
    hidden: tuple[int, ...]
    max_u: float
    actor_lr: float
    critic_lr: float
    polyak: float
    action_l2: float
    clip_obs: float
    norm_eps: float
    norm_clip: float
    clip_return: bool
    noise_eps: float
    random_eps: float
    buffer_size: int
    batch_size: int
    epochs: int
    cycles: int
    rollouts_per_cycle: int
    batches: int
    test_rollouts: int
    device: str
    shaping: ShapingSpec | None  # None: the base learner
    her_sampler: str = "index"  # index (training/her_sampler.py) | torchrl (HERReplayBuffer per run)
    norm_goals: str = "relabelled"  # HER: the normaliser's goals, relabelled (Baselines) | stored
    rollouts: str = "sync"  # sync (Baselines) | lagged | async (training/rollout_actor.py)


def ddpg_spec(cfg: DictConfig) -> DDPGSpec:
    """The spec of a Fetch job, or a ``ValueError`` naming the first key that does not fit."""
    ec, ag, sh = cfg.env, cfg.agent, cfg.shaping
    if ag.name != "ddpg":
        raise ValueError(f"env={ec.name!r} is learned by agent=ddpg, got agent.name={ag.name!r}")
    if cfg.runs < 1 or ec.workers < 1 or ec.max_steps < 1:
        raise ValueError(f"runs={cfg.runs}, env.workers={ec.workers} and env.max_steps={ec.max_steps} must be >= 1")
    if sh.name != "none" and sh.potential == "none":
        raise ValueError(f"shaping={sh.name!r} has potential=none: set shaping.potential to counter, naive or learned")
    if sh.potential not in ("none", "counter", "naive", "learned"):
        raise ValueError(f"shaping.potential={sh.potential!r}: expected none, counter, naive or learned")
    if ec.goal not in ("multi", "single"):
        raise ValueError(f"env.goal={ec.goal!r}: expected multi or single")
    if ag.her != "none" and ec.goal != "multi":
        raise ValueError(f"agent.her={ag.her!r} relabels goals: it needs env.goal=multi (the single-goal task "
                         f"does not observe its goal); use agent.her=none with env.goal=single")
    for key, allowed in (("her_sampler", ("index", "torchrl")), ("norm_goals", ("relabelled", "stored")),
                         ("rollouts", ROLLOUT_MODES)):
        if ag[key] not in allowed:
            raise ValueError(f"agent.{key}={ag[key]!r}: expected one of {allowed}")
    if ag.rollouts == "async" and str(cfg.device) != "cpu":
        raise ValueError(f"agent.rollouts=async collects in a child process on the CPU; device={cfg.device!r} is "
                         f"not supported there (use agent.rollouts=sync)")
    for key in ("actor_lr", "critic_lr"):
        if not float(ag[key]) > 0:
            raise ValueError(f"agent.{key}={ag[key]} must be > 0")
    if not 0.0 <= ag.polyak < 1.0:
        raise ValueError(f"agent.polyak={ag.polyak} must be in [0, 1)")
    obs_dim = FETCH_OBS_DIMS.get(ec.gym_id)
    if sh.potential != "none" and obs_dim is None:
        raise ValueError(f"env.gym_id={ec.gym_id!r}: subgoals need a known observation size {FETCH_OBS_DIMS}")
    return DDPGSpec(
        runs=int(cfg.runs), workers=int(ec.workers), max_steps=int(ec.max_steps), gym_id=str(ec.gym_id),
        multi_goal=ec.goal == "multi", obs_dim=obs_dim, her=str(ag.her), replay_k=int(ag.replay_k),
        gamma=float(ag.gamma), hidden=(int(ag.hidden),) * int(ag.layers), max_u=float(ag.max_u),
        actor_lr=float(ag.actor_lr), critic_lr=float(ag.critic_lr), polyak=float(ag.polyak),
        action_l2=float(ag.action_l2), clip_obs=float(ag.clip_obs), norm_eps=float(ag.norm_eps),
        norm_clip=float(ag.norm_clip), clip_return=bool(ag.clip_return), noise_eps=float(ag.noise_eps),
        random_eps=float(ag.random_eps), buffer_size=int(ag.buffer_size), batch_size=int(ag.batch_size),
        epochs=int(cfg.epochs) if cfg.epochs is not None else 0, cycles=int(ag.cycles),
        rollouts_per_cycle=int(ag.rollouts_per_cycle), batches=int(ag.batches), test_rollouts=int(ag.test_rollouts),
        device=str(cfg.device), shaping=shaping_spec(cfg, achiever="box"), her_sampler=str(ag.her_sampler),
        norm_goals=str(ag.norm_goals), rollouts=str(ag.rollouts),
    )
