"""What the pinball numba kernel (:mod:`.kernel`) takes: named tuples of numpy arrays and numbers,
built by :class:`~.engine.FusedActorCriticEngine` from the spec, the env and the shaping's tables."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["ACDraws", "ACLoop", "FourierStart", "PinballPhysics", "RadiusShaping"]


class ACLoop(NamedTuple):
    """The loop state of the runs in the batch (slot ``i`` is env ``idx[i]``) besides their
    :class:`~srs_torchrl.training.engines.kernel_out.RunCounters`, updated in place."""

    idx: np.ndarray
    theta: np.ndarray  # [n_envs, F, A] actor weights (float32)
    w: np.ndarray  # [n_envs, F, A or 1] critic weights
    s: np.ndarray  # [m, 4] ball state
    a: np.ndarray  # [m] the action to execute
    feat: np.ndarray  # [m, F] features of s (float64)


class ACDraws(NamedTuple):
    """A block's random numbers, ``[m, K]`` by slot: the action noise's uniform and random action,
    and ``[m, K, 2]`` the policy's uniforms (``a'`` at the stream's next state, a fresh ``a'``)."""

    u_noise: np.ndarray
    rand_act: np.ndarray
    u_pol: np.ndarray


class PinballPhysics(NamedTuple):
    """``PinballEnv`` as the kernel needs it (its ``PinballKernel`` arrays, reward, noise, time limit)."""

    effects: np.ndarray
    bbox: np.ndarray
    edges: np.ndarray
    n_edges: np.ndarray
    r: float
    tx: float
    ty: float
    tr: float
    paper_reward: bool
    noise: float
    max_steps: int  # 0: none


class RadiusShaping(NamedTuple):
    """``SubgoalShaping`` with a radius achiever and a fixed potential, as arrays (``on`` False: none)."""

    on: bool
    centres: np.ndarray  # [rows, K, d] float32
    radius2: np.ndarray  # [rows, K]
    valid: np.ndarray
    successors: np.ndarray
    requires: np.ndarray
    partial: bool
    indices: np.ndarray  # the observation dims the achiever compares
    pot_kind: int  # POTENTIAL_KINDS
    eta: float
    gamma: float
    zero_terminal: bool
    node0: np.ndarray  # [n_envs] the reset state's history
    count0: np.ndarray
    phi0: np.ndarray


class FourierStart(NamedTuple):
    """The Fourier basis (``low``, ``scale``, ``order``) and the reset state with its features."""

    low: np.ndarray
    scale: np.ndarray
    order: int
    start_state: np.ndarray
    start_feat: np.ndarray
