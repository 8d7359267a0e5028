"""SAC from TorchRL's parts: a TanhNormal ``ProbabilisticActor``, twin ``Q(s, a)`` critics, ``SACLoss``,
a replay buffer and ``SoftUpdate`` (the loop of TorchRL's ``sota-implementations/sac/sac.py``)."""
from __future__ import annotations

import torch
from torchrl.objectives import SACLoss, SoftUpdate

from srs_torchrl.training.domains.gym.learners.base import ReplayLearner, action_kind
from srs_torchrl.training.domains.gym.learners.nets import make_action_value, make_actor

__all__ = ["SACLearner"]


class SACLearner(ReplayLearner):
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
    what = "SAC loss"

    def __init__(self, agent: dict, env, gamma: float):
        super().__init__(agent, env, gamma)
        if action_kind(env)[0] != "continuous":
            raise ValueError("agent=sac needs a Box action space; this env's actions are discrete: use agent=dqn "
                             "or agent=ppo")
        self.init_replay(agent)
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

    def losses(self, out) -> dict[str, torch.Tensor]:
        return {k: v for k, v in out.items() if k.startswith("loss_")}
