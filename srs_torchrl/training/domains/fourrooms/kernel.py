"""The fused four-rooms step as a numba-compiled per-run loop (CPU): ``FusedSARSAEngine(kernel="numba")``.

The torch kernel of :class:`FusedSARSAEngine` spends its time in the per-call overhead of some
75 small tensor ops a step, whatever the batch. This loop runs a block of ``K`` steps for every
run still learning in one call, one run at a time (its Q rows stay in cache), composed of the
scalar twins of the torch rules, each beside its torch version and tested with it
(``tests/test_scalar_rules.py``):

- the move (:func:`~srs_torchrl.envs.fourrooms.fourrooms_move_one`), the goal reward and
  termination of ``FourRoomsEnv``, the time limit of ``StepCounter``;
- the shaping of ``SubgoalShaping`` from its own rule tabulated once
  (:meth:`SubgoalShaping.lookup_tables`, applied by :func:`~srs_torchrl.shaping.transform.lookup_step_one`)
  and :func:`~srs_torchrl.shaping.transform.shaping_term_one`;
- the Boltzmann actor's sample (:func:`~srs_torchrl.agents.qtable.gumbel_argmax`), with the
  Gumbel noise computed by torch from the same uniforms the torch kernel draws;
- the SARSA target (:func:`~srs_torchrl.agents.sarsa_loss.td0_target_one`; a' the executed next
  action, or drawn afresh at s' after a truncation; ``expected``: the softmax mean) and the SGD
  step (:func:`~srs_torchrl.agents.sarsa_loss.sgd_step_one`), rounded as torch rounds it;
- the episode log (:func:`~srs_torchrl.training.episode_log.write_episode`).

The random numbers come from torch, drawn per block in the order the torch kernel draws them step
by step (the env's generator for the slip, the global one for the actions; for the whole batch,
indexed by env), and every float32 operation is rounded as torch rounds it: for target ``sarsa``
the two kernels write the same episodes and Q tables bit for bit (``expected`` sums its softmax
in another order: the same in distribution). A checkpoint (the torch RNG states) resumes a job
bit for bit. ``tests/test_sarsa_numba.py`` checks the kernel against the torch kernel.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import torch

from srs_torchrl.agents.qtable import gumbel_argmax
from srs_torchrl.agents.sarsa_loss import sgd_step_one, softmax_mean_one, td0_target_one
from srs_torchrl.envs.fourrooms import fourrooms_move_one
from srs_torchrl.jit import njit, numba_available
from srs_torchrl.shaping.transform import lookup_step_one, shaping_term_one
from srs_torchrl.training.engines.kernel_out import (
    OUT_BATCHED, OUT_EPISODES, OUT_STEPS, OUT_TD_SUM, record_failure,
)
from srs_torchrl.training.episode_log import write_episode

__all__ = ["numba_available", "torch_add_fuses", "sarsa_block", "ERROR_NAMES", "COUNT_OVERFLOW", "SarsaLoop",
           "SarsaDraws", "FourRoomsDynamics", "LookupTables", "SarsaRates"]

#: Error codes the kernel reports (``out[OUT_ERROR]``): the NaN stop's value names.
ERROR_NAMES = {1: "reward", 2: "td_error", 3: "Q value after the update"}  # 3: Q(s, a) + lr * td overflowed
COUNT_OVERFLOW = 4  # a run counted more subgoals than its series has (a cyclic series: a bug)


class SarsaLoop(NamedTuple):
    """The loop state of the runs in the batch (slot ``i`` is env ``idx[i]``) besides their
    :class:`~srs_torchrl.training.engines.kernel_out.RunCounters`, updated in place."""

    idx: np.ndarray
    table: np.ndarray  # [n_envs, S, A] the Q table (float32)
    s: np.ndarray
    a: np.ndarray


class SarsaDraws(NamedTuple):
    """A block's random numbers: ``[K, n_envs]`` slip ``u`` and ``shift`` (by env), ``[K, 2, slots,
    A]`` the Gumbel noise of ``a_{t+1}`` and of a fresh ``a'`` (by slot)."""

    u_slip: np.ndarray
    shift: np.ndarray
    g_act: np.ndarray


class FourRoomsDynamics(NamedTuple):
    """``FourRoomsEnv`` (the ``sutton`` slip) and the time limit, as the kernel needs them."""

    move: np.ndarray
    goal: int
    start: int
    goal_reward: float
    slip: float
    max_steps: int  # 0: none


class LookupTables(NamedTuple):
    """:meth:`SubgoalShaping.lookup_tables` as numpy arrays, the rows and the reset state's history."""

    on: bool
    new_node: np.ndarray
    advanced: np.ndarray
    on_subgoal: np.ndarray
    potential: np.ndarray
    row_of: np.ndarray
    node0: np.ndarray
    count0: np.ndarray
    phi0: np.ndarray
    zero_terminal: bool
    gamma: float


class SarsaRates(NamedTuple):
    """The numbers of the SARSA update (from the domain's spec)."""

    gamma: float
    lr: float
    fused_update: bool  # torch_add_fuses()
    temperature: float
    expected: bool  # target == "expected"


def torch_add_fuses() -> bool:
    """Whether torch's CPU ``q.add(td, alpha=lr)`` (the SGD step) rounds once (a fused
    multiply-add, as its AVX2/AVX-512 kernels do) or twice. The numba loop then rounds the same
    way, so that, given the same actions, both kernels write the same Q values bit for bit."""
    g = torch.Generator().manual_seed(0)
    q, td = torch.rand(256, generator=g), torch.randn(256, generator=g)
    got = q.add(td, alpha=0.3).numpy()
    fused = (q.double() + float(np.float32(0.3)) * td.double()).float().numpy()
    return bool((got == fused).all())


@njit
def sarsa_block(n_steps, budget, lp, rc, dr, env, sh, rates, log, out):  # pragma: no cover - compiled
    """Up to ``n_steps`` steps of every run in the batch, in place; ``out``: the layout of
    :mod:`.kernel_out` (a non-finite value stops its run before its update is written)."""
    g32 = np.float32(rates.gamma)
    t32 = np.float32(rates.temperature)
    reward_goal = np.float32(env.goal_reward)
    zero = np.float32(0.0)
    limit = n_steps
    for i in range(lp.idx.shape[0]):
        r = lp.idx[i]
        if rc.episodes_done[i] >= budget:
            continue
        row = sh.row_of[r]
        si, ai = lp.s[i], lp.a[i]
        vi, ci, pi = rc.node[i], rc.count[i], rc.phi[i]
        st, er, eer = rc.steps[i], rc.ep_ret[i], rc.ep_env_ret[i]
        q = lp.table[r]
        k = 0
        while k < limit:
            # (the shift is read only where the action slips, as the torch kernel's where does)
            u = dr.u_slip[k, r] if env.slip > 0.0 else np.float32(1.0)
            shift = dr.shift[k, r] if u < env.slip else 0
            s2 = fourrooms_move_one(env.move, si, ai, env.slip, u, shift)
            term = s2 == env.goal
            reward = reward_goal if term else zero
            st += 1
            trunc = (not term) and env.max_steps > 0 and st >= env.max_steps
            done = term or trunc
            v2, c2, p2 = vi, ci, pi
            shaped = reward
            if sh.on:
                v2, c2, p2, ok = lookup_step_one(sh, row, vi, ci, s2)
                if not ok:
                    limit = record_failure(out, COUNT_OVERFLOW, i, k, c2)
                    break
                shaped = reward + shaping_term_one(pi, p2, term, sh.gamma, sh.zero_terminal)
            er += shaped
            eer += reward
            # The next state of the stream (the reset state after an episode end) and its action.
            s_next = env.start if done else s2
            a_next = gumbel_argmax(q[s_next], t32, dr.g_act[k, 0, i])
            # The bootstrap: Q(s', a') under the target rule (0 at a termination: td0_target_one).
            q_next = zero
            if term:
                pass
            elif rates.expected:
                q_next = np.float32(softmax_mean_one(q[s2], rates.temperature))
            elif trunc:
                q_next = q[s2, gumbel_argmax(q[s2], t32, dr.g_act[k, 1, i])]
            else:
                q_next = q[s2, a_next]
            q_sa = q[si, ai]
            td = td0_target_one(shaped, q_next, term, g32) - q_sa
            if not math.isfinite(shaped):
                limit = record_failure(out, 1, i, k, shaped)
                break
            if not math.isfinite(td):
                limit = record_failure(out, 2, i, k, td)
                break
            q_new = sgd_step_one(q_sa, td, rates.lr, rates.fused_update)
            if not math.isfinite(q_new):
                limit = record_failure(out, 3, i, k, q_new)
                break
            q[si, ai] = q_new
            out[OUT_TD_SUM] += abs(td)
            out[OUT_STEPS] += 1.0
            k += 1
            if done:
                e = rc.episodes_done[i]
                write_episode(log, r, e, st, term, eer, er, c2 if sh.on else 0)
                rc.episodes_done[i] = e + 1
                out[OUT_EPISODES] += 1.0
                st, er, eer = 0, zero, zero
                if sh.on:
                    vi, ci, pi = sh.node0[r], sh.count0[r], sh.phi0[r]
                else:
                    vi, ci, pi = 0, 0, zero
                si, ai = s_next, a_next
                if e + 1 >= budget:
                    break
            else:
                vi, ci, pi = v2, c2, p2
                si, ai = s_next, a_next
        lp.s[i], lp.a[i] = si, ai
        rc.node[i], rc.count[i], rc.phi[i] = vi, ci, pi
        rc.steps[i], rc.ep_ret[i], rc.ep_env_ret[i] = st, er, eer
        if k > out[OUT_BATCHED]:
            out[OUT_BATCHED] = k
