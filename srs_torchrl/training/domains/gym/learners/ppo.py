"""PPO from TorchRL's parts: a ``ProbabilisticActor``, a ``ValueOperator``, ``GAE`` and ``ClipPPOLoss``
(the update of TorchRL's ``sota-implementations/ppo/ppo_mujoco.py``), discrete or continuous actions."""
from __future__ import annotations

import torch
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from srs_torchrl.training.domains.gym.learners.base import GymLearner
from srs_torchrl.training.domains.gym.learners.nets import make_actor, make_state_value

__all__ = ["PPOLearner"]


class PPOLearner(GymLearner):
    """Clipped PPO: per collector batch ``[num_envs, T]``, GAE advantages (bootstrapping through
    truncations, not terminations), then ``epochs`` passes of shuffled mini-batches.

    Examples:
        >>> from srs_torchrl.training.domains.gym.env import make_gym_env
        >>> from srs_torchrl.training.domains.gym.spec import GymSpec
        >>> env = make_gym_env(GymSpec("CartPole-v1", 2, 1, 1, 0.99, {}), seed=0)
        >>> agent = dict(lr=3e-4, hidden=[16], frames_per_batch=8, epochs=2, mini_batch_size=4, gae_lambda=0.95,
        ...              clip_epsilon=0.2, entropy_coeff=0.0, critic_coeff=0.25, loss_critic_type="l2",
        ...              normalize_advantage=True, max_grad_norm=0.5)
        >>> learner = PPOLearner(agent, env, 0.99)
        >>> sorted(learner.update(env.rollout(4, learner.policy)))
        ['loss_critic', 'loss_objective']
    """

    name = "ppo"

    def __init__(self, agent: dict, env, gamma: float):
        super().__init__(agent, env, gamma)
        for key in ("lr", "frames_per_batch", "epochs", "mini_batch_size"):
            if not agent[key] > 0:
                raise ValueError(f"agent.{key}={agent[key]}: expected > 0")
        self.policy = make_actor(env, agent["hidden"])
        self.critic = make_state_value(env, agent["hidden"])
        self.gae = GAE(gamma=gamma, lmbda=agent["gae_lambda"], value_network=self.critic, average_gae=False)
        self.loss = ClipPPOLoss(self.policy, self.critic, clip_epsilon=agent["clip_epsilon"],
                                entropy_bonus=agent["entropy_coeff"] > 0, entropy_coeff=agent["entropy_coeff"],
                                critic_coeff=agent["critic_coeff"], loss_critic_type=agent["loss_critic_type"],
                                normalize_advantage=agent["normalize_advantage"])
        self.optimizer = torch.optim.Adam(self.loss.parameters(), lr=agent["lr"], eps=1e-5)
        self.frames_per_batch = int(agent["frames_per_batch"])

    def update(self, batch) -> dict[str, float]:
        with torch.no_grad():
            batch = self.gae(batch.detach())  # [num_envs, T]: time is the last batch dim
        flat = batch.reshape(-1)
        mb = min(int(self.agent["mini_batch_size"]), flat.numel())
        sums: dict[str, float] = {}
        n = 0
        for _ in range(int(self.agent["epochs"])):
            perm = torch.randperm(flat.numel())
            for start in range(0, flat.numel() - mb + 1, mb):
                out = self.loss(flat[perm[start:start + mb]])
                losses = {k: v for k, v in out.items() if k.startswith("loss_")}
                self.gradient_step(sum(losses.values()), self.loss.parameters(), self.optimizer, "PPO loss")
                for k, v in losses.items():
                    sums[k] = sums.get(k, 0.0) + v.item()
                n += 1
        return {k: v / max(n, 1) for k, v in sums.items()}
