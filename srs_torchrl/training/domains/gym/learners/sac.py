"""SAC from TorchRL's parts: a TanhNormal ``ProbabilisticActor``, twin ``Q(s, a)`` critics, ``SACLoss``,
a replay buffer and ``SoftUpdate`` (the loop of TorchRL's ``sota-implementations/sac/sac.py``)."""
from __future__ import annotations

import torch
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.objectives import SACLoss, SoftUpdate

from srs_torchrl.training.domains.gym.learners.base import GymLearner, action_kind
from srs_torchrl.training.domains.gym.learners.nets import make_action_value, make_actor

__all__ = ["SACLearner"]


class SACLearner(GymLearner):
    """SAC over a Box action space, with a learned temperature (``alpha``).

    Examples:
        >>> from srs_torchrl.training.domains.gym.env import make_gym_env
        >>> from srs_torchrl.training.domains.gym.spec import GymSpec
        >>> env = make_gym_env(GymSpec("MountainCarContinuous-v0", 2, 1, 1, 0.99, {}), seed=0)
        >>> agent = dict(lr=3e-4, hidden=[16], buffer_size=100, batch_size=8, frames_per_batch=8, utd=1.0,
        ...              init_random_frames=0, polyak=0.995, alpha_init=1.0, num_qvalue_nets=2, max_grad_norm=None)
        >>> learner = SACLearner(agent, env, 0.99)
        >>> sorted(learner.update(env.rollout(4, learner.policy)))
        ['loss_actor', 'loss_alpha', 'loss_qvalue']
    """

    name = "sac"

    def __init__(self, agent: dict, env, gamma: float):
        super().__init__(agent, env, gamma)
        if action_kind(env)[0] != "continuous":
            raise ValueError("agent=sac needs a Box action space; this env's actions are discrete: use agent=dqn "
                             "or agent=ppo")
        for key in ("lr", "batch_size", "buffer_size", "frames_per_batch"):
            if not agent[key] > 0:
                raise ValueError(f"agent.{key}={agent[key]}: expected > 0")
        if not 0.0 <= agent["polyak"] < 1.0:
            raise ValueError(f"agent.polyak={agent['polyak']}: expected a value in [0, 1)")
        self.policy = make_actor(env, agent["hidden"], torch.nn.ReLU)
        self.qvalue = make_action_value(env, agent["hidden"])
        self.loss = SACLoss(self.policy, self.qvalue, num_qvalue_nets=agent["num_qvalue_nets"], loss_function="l2",
                            alpha_init=agent["alpha_init"], delay_qvalue=True,
                            action_spec=env.action_spec_unbatched)
        self.loss.make_value_estimator(gamma=gamma)
        self.target = SoftUpdate(self.loss, eps=agent["polyak"])
        # One Adam over actor, critics and alpha: SACLoss detaches what each term must not move,
        # so this equals three optimisers of the same learning rate (the sota script's).
        self.optimizer = torch.optim.Adam(self.loss.parameters(), lr=agent["lr"])
        self.buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(agent["buffer_size"]),
                                             batch_size=agent["batch_size"])
        self.frames_per_batch = int(agent["frames_per_batch"])
        self.init_random_frames = int(agent["init_random_frames"])
        self._frames, self._owed = 0, 0.0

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
            out = self.loss(self.buffer.sample())
            losses = {k: v for k, v in out.items() if k.startswith("loss_")}
            self.gradient_step(sum(losses.values()), self.loss.parameters(), self.optimizer, "SAC loss")
            self.target.step()
            for k, v in losses.items():
                sums[k] = sums.get(k, 0.0) + v.item()
            n += 1
        return {k: v / n for k, v in sums.items()} if n else {}
