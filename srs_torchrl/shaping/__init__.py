"""Subgoal-based reward shaping as a TorchRL transform (no Hydra, no learners)."""
from srs_torchrl.shaping.achievers import (
    Achiever, BoxAchiever, ExactAchiever, FlagAchiever, RadiusAchiever, RegionAchiever, make_achiever,
)
from srs_torchrl.shaping.learned_potential import LearnedPotential
from srs_torchrl.shaping.potential_factory import make_potential
from srs_torchrl.shaping.potentials import CounterPotential, NaivePotential, NaiveTransitionPotential, Potential
from srs_torchrl.shaping.series import SubgoalSeries
from srs_torchrl.shaping.subgoal_file import SubgoalFile, SubgoalFileError, load_subgoal_file, parse_subgoal_doc
from srs_torchrl.shaping.transform import TERMINAL_POTENTIALS, SubgoalShaping

__all__ = [
    "Achiever", "BoxAchiever", "CounterPotential", "ExactAchiever", "FlagAchiever", "LearnedPotential", "NaivePotential",
    "NaiveTransitionPotential", "Potential", "RadiusAchiever", "RegionAchiever", "SubgoalFile", "SubgoalFileError",
    "SubgoalSeries", "SubgoalShaping", "TERMINAL_POTENTIALS", "load_subgoal_file", "make_achiever", "make_potential",
    "parse_subgoal_doc",
]
