"""Subgoal shaping for Gymnasium users (Stable-Baselines3, CleanRL, ...): wrappers over the rules
of :class:`srs_torchrl.shaping.SubgoalShaping`. Needs ``gymnasium``."""
from srs_torchrl.gym.predicates import SubgoalPredicates
from srs_torchrl.gym.wrapper import SubgoalShapingWrapper

__all__ = ["SubgoalPredicates", "SubgoalShapingWrapper"]
