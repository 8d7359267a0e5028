"""The learners of Gymnasium jobs, by ``agent.name``: TorchRL's DQN, PPO and SAC losses."""
from srs_torchrl.training.domains.gym.learners.base import GymLearner
from srs_torchrl.training.domains.gym.learners.dqn import DQNLearner
from srs_torchrl.training.domains.gym.learners.ppo import PPOLearner
from srs_torchrl.training.domains.gym.learners.sac import SACLearner

__all__ = ["GymLearner", "DQNLearner", "PPOLearner", "SACLearner", "LEARNER_CLASSES"]

#: ``agent.name`` -> learner class.
LEARNER_CLASSES = {"dqn": DQNLearner, "ppo": PPOLearner, "sac": SACLearner}
