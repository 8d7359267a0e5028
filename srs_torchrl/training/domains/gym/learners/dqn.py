"""Double DQN from TorchRL's parts: ``QValueActor``, ``EGreedyModule``, ``DQNLoss``, a replay buffer and
``HardUpdate``/``SoftUpdate`` (the loop of TorchRL's ``sota-implementations/dqn/dqn_cartpole.py``)."""
from __future__ import annotations

import torch
from tensordict.nn import TensorDictSequential
from torchrl.data import Composite
from torchrl.modules import MLP, EGreedyModule, QValueActor
from torchrl.objectives import DQNLoss, HardUpdate, SoftUpdate

from srs_torchrl.training.domains.gym.learners.base import ReplayLearner, action_kind, obs_dim

__all__ = ["DQNLearner"]


class DQNLearner(ReplayLearner):
    """DQN (double by default) with epsilon-greedy annealing over a Discrete action space.

    Each collected batch goes into the replay buffer; after ``init_random_frames`` random frames,
    ``utd`` gradient steps per collected frame on ``batch_size`` samples, the target network
    updated after each (hard every ``target_interval`` steps, or soft with ``tau``).

    Examples:
        >>> from srs_torchrl.training.domains.gym.env import make_gym_env
        >>> from srs_torchrl.training.domains.gym.spec import GymSpec
        >>> env = make_gym_env(GymSpec("CartPole-v1", 2, 1, 1, 0.99, {}), seed=0)
        >>> agent = dict(lr=1e-3, hidden=[16], double_dqn=True, buffer_size=100, batch_size=8, frames_per_batch=4,
        ...              utd=1.0, init_random_frames=0, eps_start=1.0, eps_end=0.05, annealing_frames=100,
        ...              target_update="hard", target_interval=10, tau=0.005, max_grad_norm=None)
        >>> learner = DQNLearner(agent, env, 0.99)
        >>> batch = env.rollout(4, learner.policy).reshape(-1)
        >>> sorted(learner.update(batch))
        ['loss']
    """

    name = "dqn"
    what = "DQN loss"

    def __init__(self, agent: dict, env, gamma: float):
        super().__init__(agent, env, gamma)
        kind, n = action_kind(env)
        if kind != "discrete":
            raise ValueError("agent=dqn needs a Discrete action space; this env's actions are continuous: use "
                             "agent=sac or agent=ppo")
        self.init_replay(agent)
        spec = env.action_spec_unbatched
        mlp = MLP(in_features=obs_dim(env), out_features=n, num_cells=list(agent["hidden"]),
                  activation_class=torch.nn.ReLU)
        self.qnet = QValueActor(mlp, in_keys=["observation"], spec=Composite(action=spec))
        self.greedy = EGreedyModule(spec, eps_init=agent["eps_start"], eps_end=agent["eps_end"],
                                    annealing_num_steps=agent["annealing_frames"])
        self.policy = TensorDictSequential(self.qnet, self.greedy)
        self.loss = DQNLoss(self.qnet, loss_function="l2", delay_value=True, double_dqn=agent["double_dqn"],
                            action_space=spec)
        self.loss.make_value_estimator(gamma=gamma)
        if agent["target_update"] == "hard":
            self.target = HardUpdate(self.loss, value_network_update_interval=agent["target_interval"])
        elif agent["target_update"] == "soft":
            self.target = SoftUpdate(self.loss, tau=agent["tau"])
        else:
            raise ValueError(f"agent.target_update={agent['target_update']!r}: expected hard or soft")
        self.optimizer = torch.optim.Adam(self.loss.parameters(), lr=agent["lr"])

    def after_batch(self, frames: int) -> None:
        self.greedy.step(frames)

    def losses(self, out) -> dict[str, torch.Tensor]:
        return {"loss": out["loss"]}
