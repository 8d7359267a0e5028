"""What every Gymnasium learner shares: the networks' input size, the action kind, the gradient step."""
from __future__ import annotations

import torch
from torchrl.data import Bounded, Categorical, LazyTensorStorage, OneHot, TensorDictReplayBuffer

from srs_torchrl.training.checkpoint import NonFiniteError

__all__ = ["GymLearner", "ReplayLearner", "action_kind", "obs_dim"]


def obs_dim(env) -> int:
    """The size of the flat ``observation`` the networks read; a clear error for images and dicts."""
    spec = env.observation_spec.get("observation", None)
    if spec is None:
        raise ValueError(f"the env has no 'observation' entry (it has {list(env.observation_spec.keys())}): add a "
                         f"gymnasium wrapper that flattens its observation (env.wrappers, e.g. "
                         f"gymnasium.wrappers:FlattenObservation)")
    shape = spec.shape[len(env.batch_size):]
    if len(shape) != 1:
        raise ValueError(f"the observation has shape {tuple(shape)}: the MLP learners need a flat vector; add "
                         f"gymnasium.wrappers:FlattenObservation to env.wrappers")
    return int(shape[0])


def action_kind(env) -> tuple[str, int]:
    """``('discrete', n actions)`` or ``('continuous', action dims)``."""
    spec = env.action_spec_unbatched
    if isinstance(spec, (Categorical, OneHot)):
        return "discrete", int(spec.space.n)
    if isinstance(spec, Bounded) and spec.shape and len(spec.shape) == 1:
        return "continuous", int(spec.shape[-1])
    raise ValueError(f"unsupported action space {type(spec).__name__}{tuple(spec.shape)}: expected a Discrete or a "
                     f"1-d Box action space")


class GymLearner:
    """A learner of a Gymnasium job: the collector's ``policy``, its batch size, and ``update(batch)``.

    Subclasses (:class:`DQNLearner`, :class:`PPOLearner`, :class:`SACLearner`) build TorchRL's
    modules, loss and optimiser from the agent config; ``update`` learns from one collector batch
    ``[num_envs, T]`` and returns its mean losses. ``frames_per_batch`` counts env steps of all
    copies together; ``init_random_frames`` are taken with uniformly random actions.

    Examples:
        >>> # see srs_torchrl.training.domains.gym.learners.LEARNER_CLASSES
    """

    name = "base"
    frames_per_batch: int
    init_random_frames: int = 0

    def __init__(self, agent: dict, env, gamma: float):
        self.agent, self.gamma = agent, gamma

    def update(self, batch) -> dict[str, float]:
        raise NotImplementedError

    def after_batch(self, frames: int) -> None:
        """After each collected batch of ``frames`` env steps (exploration schedules)."""

    def gradient_step(self, loss: torch.Tensor, params, optimizer, what: str) -> None:
        """``loss.backward()``, the optional norm clip, ``optimizer.step()``; a non-finite loss stops the job."""
        if not bool(torch.isfinite(loss)):
            raise NonFiniteError(f"non-finite {what} ({loss.item()})")
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        clip = self.agent.get("max_grad_norm")
        if clip is not None:
            torch.nn.utils.clip_grad_norm_(params, clip)
        optimizer.step()


class ReplayLearner(GymLearner):
    """An off-policy learner (DQN, SAC): each collected batch goes into a replay buffer; after
    ``init_random_frames`` frames, ``utd`` gradient steps per collected frame on ``batch_size``
    samples, each followed by the target network's update (``self.target.step()``).

    Subclasses build ``loss``, ``optimizer`` and ``target``, call :meth:`init_replay`, and say in
    :meth:`losses` which terms of the loss's output one gradient step minimises (their sum) and logs.

    Examples:
        >>> # see DQNLearner and SACLearner
    """

    what = "loss"  # the NaN stop's name of the minimised loss

    def init_replay(self, agent: dict) -> None:
        for key in ("lr", "batch_size", "buffer_size", "frames_per_batch"):
            if not agent[key] > 0:
                raise ValueError(f"agent.{key}={agent[key]}: expected > 0")
        self.buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(agent["buffer_size"]),
                                             batch_size=agent["batch_size"])
        self.frames_per_batch = int(agent["frames_per_batch"])
        self.init_random_frames = int(agent["init_random_frames"])
        self._frames, self._owed = 0, 0.0

    def losses(self, out) -> dict[str, torch.Tensor]:
        raise NotImplementedError

    def update(self, batch) -> dict[str, float]:
        flat = batch.detach().reshape(-1)
        self.buffer.extend(flat)
        self._frames += flat.numel()
        if self._frames < max(self.init_random_frames, self.agent["batch_size"]):
            return {}
        self._owed += self.agent["utd"] * flat.numel()
        sums, n = {}, 0
        while self._owed >= 1.0:
            self._owed -= 1.0
            losses = self.losses(self.loss(self.buffer.sample()))
            self.gradient_step(sum(losses.values()), self.loss.parameters(), self.optimizer, self.what)
            self.target.step()
            for k, v in losses.items():
                sums[k] = sums.get(k, 0.0) + v.item()
            n += 1
        return {k: v / n for k, v in sums.items()} if n else {}
