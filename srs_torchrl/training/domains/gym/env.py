"""The env of a Gymnasium job: ``gymnasium.make(id, **kwargs)`` with its wrappers, ``num_envs``
copies in one vector env, in TorchRL's ``GymWrapper``, with the step counter, the shaping and the
episode sums on top (the same transforms as the paper's domains)."""
from __future__ import annotations

import difflib
import importlib
from functools import partial

import torch
from omegaconf import DictConfig
from torchrl.envs import Compose, DoubleToFloat, DTypeCastTransform, EnvBase, GymWrapper, ObservationNorm, RewardSum, \
    StepCounter, TransformedEnv

from srs_torchrl.shaping import SubgoalShaping
from srs_torchrl.training.domains.gym.spec import GymSpec

__all__ = ["build_gym_base_env", "check_gym_id", "import_object", "make_gym_env", "make_one"]


def import_object(path: str, what: str):
    """``'module:attr'`` -> the object; a clear error naming ``what`` where it does not exist."""
    module, _, attr = str(path).partition(":")
    try:
        obj = importlib.import_module(module)
    except ImportError as e:
        raise ValueError(f"{what}={path!r}: cannot import module {module!r} ({e})") from None
    for part in attr.split(".") if attr else []:
        if not hasattr(obj, part):
            raise ValueError(f"{what}={path!r}: module {module!r} has no {attr!r}")
        obj = getattr(obj, part)
    return obj


def check_gym_id(env_id: str, imports=()) -> None:
    """Raises a ``ValueError`` before training if ``env_id`` is not a registered Gymnasium id.

    Examples:
        >>> check_gym_id("CartPole-v1")
        >>> check_gym_id("CartPol-v1")
        Traceback (most recent call last):
        ...
        ValueError: env.id='CartPol-v1' is not a registered Gymnasium environment (did you mean 'CartPole-v1' ...
    """
    import gymnasium as gym

    for module in imports:
        import_object(module, "env.imports")
    if env_id in gym.registry:
        return
    close = difflib.get_close_matches(env_id, list(gym.registry), n=3)
    hint = f"did you mean {' or '.join(map(repr, close))}?" if close else "no registered id is close to it"
    raise ValueError(f"env.id={env_id!r} is not a registered Gymnasium environment ({hint}); an id that a package "
                     f"registers needs that package in env.imports (e.g. env.imports=[minigrid])")


def make_one(spec: GymSpec):
    """One copy of the task: ``gymnasium.make`` with the spec's kwargs and time limit, then its wrappers."""
    import gymnasium as gym

    kwargs = dict(spec.kwargs)
    if spec.max_steps is not None:
        kwargs["max_episode_steps"] = spec.max_steps
    env = gym.make(spec.id, **kwargs)
    for w in spec.wrappers:
        env = import_object(w, "env.wrappers")(env)
    return env


def _make_with_predicates(spec: GymSpec, subgoals):
    return subgoals.wrap_predicates(make_one(spec))


def make_gym_env(spec: GymSpec, seed: int, shaping: SubgoalShaping | None = None, subgoals=None, *,
                 env_return: bool = True) -> TransformedEnv:
    """``spec.num_envs`` copies of the task, seeded ``seed``, with ``StepCounter``, ``shaping`` and ``RewardSum``.

    With ``shaping``, ``RewardSum`` also sums the unshaped ``env_reward`` (``episode_env_reward``:
    the env return the job logs); ``env_return=False`` leaves that sum out (``episode_reward``
    only, as without shaping: what ``benchmarks/gym_shaping_overhead.py`` compares the shaping with).

    Integer observations (MiniGrid's codes) are cast to float32 and float64 ones converted, so the
    networks see float32; ``spec.obs_scale`` multiplies them. Shaping reads the observation as the
    env gives it (before the scale), so subgoal states are written in the env's own units.

    Examples:
        >>> from srs_torchrl.training.domains.gym.spec import GymSpec
        >>> env = make_gym_env(GymSpec("CartPole-v1", 2, 1, 1, 0.99, {}), seed=0)
        >>> env.batch_size, env.rollout(3)["next", "step_count"].shape
        (torch.Size([2]), torch.Size([2, 3, 1]))
    """
    import gymnasium as gym

    check_gym_id(spec.id, spec.imports)
    predicates = subgoals is not None and subgoals.is_predicate  # a file of predicates: their flags in `info`
    fns = [partial(_make_with_predicates, spec, subgoals) if predicates else partial(make_one, spec)] * spec.num_envs
    mode = gym.vector.AutoresetMode.SAME_STEP
    vec = (gym.vector.SyncVectorEnv(fns, autoreset_mode=mode) if spec.vector == "sync"
           else gym.vector.AsyncVectorEnv(fns, autoreset_mode=mode))
    base = GymWrapper(vec, categorical_action_encoding=True, device=spec.device)
    if predicates:
        base.set_info_dict_reader(subgoals.info_reader((spec.num_envs,)))
    base.set_seed(seed)
    env = TransformedEnv(base, job_transforms(base, spec, shaping, env_return=env_return))
    env.observation_spec  # compose the specs now: bad subgoals fail here, before training
    return env


def job_transforms(base: EnvBase, spec: GymSpec, shaping: SubgoalShaping | None = None, *,
                   env_return: bool = True) -> Compose:
    """The transforms of a Gymnasium job over the batched env ``base``: ``StepCounter``, ``shaping``,
    ``RewardSum`` (of ``env_reward`` too with shaping and ``env_return``), the float32 cast of the
    observation and ``spec.obs_scale``. :func:`make_gym_env` puts them on its vector env;
    ``benchmarks/gym_shaping_overhead.py`` on a ``SerialEnv`` of copies as well.

    Examples:
        >>> from srs_torchrl.training.domains.gym.spec import GymSpec
        >>> spec = GymSpec("CartPole-v1", 2, 1, 1, 0.99, {})
        >>> [type(t).__name__ for t in job_transforms(make_gym_env(spec, seed=0).base_env, spec)]
        ['StepCounter', 'RewardSum']
    """
    transforms = [StepCounter()]
    reward_keys = ["reward"]
    if shaping is not None:
        transforms.append(shaping)
        if env_return:
            reward_keys.append("env_reward")
    transforms.append(RewardSum(in_keys=reward_keys))
    dtype = base.observation_spec["observation"].dtype
    if dtype == torch.float64:
        transforms.append(DoubleToFloat(in_keys=["observation"]))
    elif not dtype.is_floating_point:
        transforms.append(DTypeCastTransform(dtype, torch.float32, in_keys=["observation"]))
    if spec.obs_scale is not None:
        transforms.append(ObservationNorm(loc=0.0, scale=spec.obs_scale, in_keys=["observation"]))
    return Compose(*transforms)


def build_gym_base_env(env_cfg: DictConfig, batch_size: int, device: str, seed: int) -> EnvBase:
    """The registry's ``Domain.env``: the batched base env (``batch_size`` copies), no transforms."""
    spec = GymSpec(id=str(env_cfg.id), num_envs=batch_size, episodes=1, learnings=1, gamma=1.0, agent={},
                   kwargs=dict(env_cfg.kwargs), imports=tuple(env_cfg.imports), wrappers=tuple(env_cfg.wrappers),
                   max_steps=env_cfg.max_steps, device=device)
    return make_gym_env(spec, seed).base_env
