"""Subgoal-based reward shaping as a TorchRL transform (no Hydra, no learners)."""
from srs_torchrl.shaping.achievers import Achiever, BoxAchiever, ExactAchiever, RadiusAchiever, make_achiever
from srs_torchrl.shaping.learned_potential import LearnedPotential
from srs_torchrl.shaping.potential_factory import make_potential
from srs_torchrl.shaping.potentials import CounterPotential, NaivePotential, NaiveTransitionPotential, Potential
from srs_torchrl.shaping.series import SubgoalSeries
from srs_torchrl.shaping.transform import TERMINAL_POTENTIALS, SubgoalShaping

__all__ = [
    "Achiever", "BoxAchiever", "CounterPotential", "ExactAchiever", "LearnedPotential", "NaivePotential",
    "NaiveTransitionPotential", "Potential", "RadiusAchiever", "SubgoalSeries", "SubgoalShaping", "TERMINAL_POTENTIALS", "make_achiever",
    "make_potential",
]
