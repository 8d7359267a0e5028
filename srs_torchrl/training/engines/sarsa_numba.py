"""The fused four-rooms step as a numba-compiled per-run loop (CPU): ``FusedSARSAEngine(kernel="numba")``.

The torch kernel of :class:`FusedSARSAEngine` spends its time in the per-call overhead of some
75 small tensor ops a step, whatever the batch. This loop runs a block of ``K`` steps for every
run still learning in one call, one run at a time (its Q rows stay in cache), with the same
rules as the torch ops it stands for:

- the dynamics of :func:`~srs_torchrl.envs.fourrooms.fourrooms_move` (the ``"sutton"`` slip:
  with ``u < slip`` the executed action is ``(a + shift) % 4``; the next state from the move
  table), the goal reward and termination of ``FourRoomsEnv``, the time limit of ``StepCounter``;
- the shaping of ``SubgoalShaping`` through its own rule tabulated once
  (:meth:`SubgoalShaping.lookup_tables`: next node, advanced, on-subgoal, potential), and
  :func:`~srs_torchrl.shaping.transform.shaping_term` (``gamma * Phi' - Phi``, ``Phi' = 0`` at a
  termination under ``"zero"``);
- the Boltzmann actor's sample (``gumbel_max``: ``argmax(Q(s, .) / temperature + G)``), with
  the Gumbel noise ``G`` computed by torch from the same uniforms the torch kernel draws;
- the SARSA target of :func:`~srs_torchrl.agents.sarsa_loss.td0_target` (a' the executed next
  action, or drawn afresh at s' after a truncation; ``expected``: the softmax mean) and the SGD
  step on ``SARSALoss``, ``Q(s, a) += lr * td``, in float32 as the table, each operation rounded
  as torch rounds it (:func:`torch_add_fuses`).

Finished episodes are written straight into the preallocated :class:`EpisodeLog` arrays. The
random numbers come from torch, drawn per block in the order the torch kernel draws them step by
step (the env's generator for the slip, the global one for the actions; for the whole batch,
indexed by env), and every float32 operation is rounded as torch rounds it: for target ``sarsa``
the two kernels write the same episodes and Q values bit for bit (``expected`` sums its softmax
in another order: the same in distribution). A checkpoint (the torch RNG states) resumes a job
bit for bit. ``tests/test_sarsa_numba.py`` checks the kernel against the torch kernel.
"""
from __future__ import annotations

import math

import numpy as np
import torch

from srs_torchrl.training.engines.numba_episode_log import write_episode

try:  # numba is a dependency; the guard only keeps the torch kernel usable without it
    from numba import njit
except ImportError:  # pragma: no cover
    njit = None

__all__ = ["numba_available", "torch_add_fuses", "gumbel_argmax", "softmax_mean", "sarsa_block", "STATUS_OK", "STATUS_NONFINITE_REWARD",
           "STATUS_NONFINITE_TD", "STATUS_COUNT_OVERFLOW", "STATUS_NONFINITE_Q"]

STATUS_OK = -1
STATUS_NONFINITE_REWARD = 0
STATUS_NONFINITE_TD = 1
STATUS_COUNT_OVERFLOW = 2
STATUS_NONFINITE_Q = 3  # the update overflowed: Q(s, a) + lr * td is not finite (not written)


def numba_available() -> bool:
    return njit is not None


def torch_add_fuses() -> bool:
    """Whether torch's CPU ``q.add(td, alpha=lr)`` (the SGD step) rounds once (a fused
    multiply-add, as its AVX2/AVX-512 kernels do) or twice. The numba loop then rounds the same
    way, so that, given the same actions, both kernels write the same Q values bit for bit."""
    g = torch.Generator().manual_seed(0)
    q, td = torch.rand(256, generator=g), torch.randn(256, generator=g)
    got = q.add(td, alpha=0.3).numpy()
    fused = (q.double() + float(np.float32(0.3)) * td.double()).float().numpy()
    return bool((got == fused).all())


def _gumbel_argmax(q, temperature, gumbel):  # pragma: no cover - compiled
    """``argmax(q / temperature + gumbel)`` in float32, the first of equals: ``gumbel_max`` on
    the logits of ``BoltzmannLogits``, given the noise ``-log(-log(u))`` that torch computed."""
    best, best_j = q[0] / temperature + gumbel[0], 0
    for j in range(1, q.shape[0]):
        x = q[j] / temperature + gumbel[j]
        if x > best:
            best, best_j = x, j
    return best_j


def _softmax_mean(q, temperature):  # pragma: no cover - compiled
    """``sum_a softmax(q / temperature)_a q_a`` (the expected-SARSA bootstrap), float64."""
    n = q.shape[0]
    top = q[0]
    for j in range(1, n):
        if q[j] > top:
            top = q[j]
    total, acc = 0.0, 0.0
    for j in range(n):
        w = math.exp((np.float64(q[j]) - top) / temperature)
        total += w
        acc += w * q[j]
    return acc / total


def _sarsa_block(n_steps, table, env_of, s, a, node, count, phi, steps, ep_ret, ep_env_ret, episodes_done,
                 budget, move, goal, start, goal_reward, slip, u_slip, shift, g_act, max_steps,
                 shaped_on, new_node, advanced, on_subgoal, potential, row_of, node0, count0, phi0, terminal_zero,
                 gamma, lr, fused_update, temperature, expected, log_steps, log_term, log_env_ret, log_shaped_ret, log_subgoals,
                 filled, out):  # pragma: no cover - compiled
    """Up to ``n_steps`` steps of every run in the batch (slot ``i`` is env ``env_of[i]``).

    Random numbers are ``[n_steps, n_envs]`` (slip ``u``, ``shift``, by env) and ``[n_steps, 2,
    slots, n_actions]`` (Gumbel noise of ``a_{t+1}`` and of a fresh ``a'``, by slot). Loop state (``s`` ...
    ``episodes_done``) is updated in place; ``out`` (float64 [6]) receives
    the sum of |td|, the learned steps, the episodes finished, the most steps any run took, and
    on a non-finite value the slot and the step at which it occurred (before its update).
    Returns :data:`STATUS_OK` or the kind of non-finite value."""
    n_actions = table.shape[2]
    max_count = potential.shape[0] - 1
    g32 = np.float32(gamma)
    lr32 = np.float32(lr)
    t32 = np.float32(temperature)
    reward_goal = np.float32(goal_reward)
    zero = np.float32(0.0)
    for i in range(env_of.shape[0]):
        r = env_of[i]
        if episodes_done[i] >= budget:
            continue
        row = row_of[r]
        si, ai = s[i], a[i]
        vi, ci, pi = node[i], count[i], phi[i]
        st, er, eer = steps[i], ep_ret[i], ep_env_ret[i]
        q = table[r]
        k = 0
        while k < n_steps:
            # FourRoomsEnv._step: the sutton slip, then the move table (a wall keeps the state).
            ex = ai
            if slip > 0.0 and u_slip[k, r] < slip:
                ex = (ai + shift[k, r]) % n_actions
            s2 = move[si, ex]
            term = s2 == goal
            reward = reward_goal if term else zero
            st += 1
            trunc = (not term) and max_steps > 0 and st >= max_steps
            done = term or trunc
            # SubgoalShaping._step, from its tables.
            if shaped_on:
                v2 = new_node[row, vi, s2]
                adv = advanced[row, vi, s2]
                c2 = ci + (1 if adv else 0)
                if c2 > max_count:  # cannot happen on an acyclic series; never index past the table
                    out[4], out[5] = i, k
                    return STATUS_COUNT_OVERFLOW
                p2 = potential[c2, v2, 1 if on_subgoal[row, s2] else 0, 1 if adv else 0]
                p_end = zero if (term and terminal_zero) else p2
                shaped = reward + (g32 * p_end - pi)
            else:
                v2, c2, p2 = vi, ci, pi
                shaped = reward
            er += shaped
            eer += reward
            # The next state of the stream (the reset state after an episode end) and its action.
            s_next = start if done else s2
            a_next = _gumbel_argmax(q[s_next], t32, g_act[k, 0, i])
            # The bootstrap: 0 at a termination, else Q(s', a') under the target rule.
            if term:
                q_next = zero
            elif expected:
                q_next = np.float32(_softmax_mean(q[s2], temperature))
            elif trunc:
                q_next = q[s2, _gumbel_argmax(q[s2], t32, g_act[k, 1, i])]
            else:
                q_next = q[s2, a_next]
            q_sa = q[si, ai]
            td = (shaped + g32 * q_next) - q_sa
            if not math.isfinite(shaped):
                out[4], out[5] = i, k
                return STATUS_NONFINITE_REWARD
            if not math.isfinite(td):
                out[4], out[5] = i, k
                return STATUS_NONFINITE_TD
            if fused_update:  # torch's add(td, alpha=lr): one rounding of q + lr * td (float64 holds lr * td exactly)
                q_new = np.float32(np.float64(q_sa) + np.float64(lr32) * np.float64(td))
            else:
                q_new = q_sa + lr32 * td
            if not math.isfinite(q_new):
                out[4], out[5] = i, k
                return STATUS_NONFINITE_Q
            q[si, ai] = q_new
            out[0] += abs(td)
            out[1] += 1.0
            k += 1
            if done:
                e = episodes_done[i]
                write_episode(log_steps, log_term, log_env_ret, log_shaped_ret, log_subgoals, filled, r, e, st, term,
                              eer, er, c2 if shaped_on else 0)
                episodes_done[i] = e + 1
                out[2] += 1.0
                st, er, eer = 0, zero, zero
                if shaped_on:
                    vi, ci, pi = node0[r], count0[r], phi0[r]
                else:
                    vi, ci, pi = 0, 0, zero
                si, ai = s_next, a_next
                if e + 1 >= budget:
                    break
            else:
                vi, ci, pi = v2, c2, p2
                si, ai = s_next, a_next
        s[i], a[i] = si, ai
        node[i], count[i], phi[i] = vi, ci, pi
        steps[i], ep_ret[i], ep_env_ret[i] = st, er, eer
        if k > out[3]:
            out[3] = k
    return STATUS_OK


if njit is not None:
    gumbel_argmax = njit(cache=True)(_gumbel_argmax)
    softmax_mean = njit(cache=True)(_softmax_mean)
    _gumbel_argmax = gumbel_argmax  # the block kernel calls the compiled ones
    _softmax_mean = softmax_mean
    sarsa_block = njit(cache=True)(_sarsa_block)
else:  # pragma: no cover
    gumbel_argmax = softmax_mean = sarsa_block = None
