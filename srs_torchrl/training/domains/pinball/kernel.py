"""The fused pinball actor-critic step as one numba kernel (``engine=fused kernel=numba``, CPU).

``FusedActorCriticEngine`` with ``kernel=torch`` composes the torch versions of the rules on
``[runs, ...]`` tensors; its cost at 1000 runs is memory traffic (every step reads and writes
the ``[runs, 256, 5]`` actor and critic weights several times). This kernel runs a *block* of
``K`` env steps of one run at a time, while that run's weights (10 KB) sit in the L1 cache, then
the next run: runs are independent (their own weights, ball and random numbers), so the order
changes nothing. Every rule is the one the TorchRL modules use, written per element:

- the physics: :func:`srs_torchrl.envs.pinball_numba.ball_step` (the same compiled function
  ``PinballEnv`` calls on CPU; not a copy), the action noise of :func:`executed_action` and the
  reward of :func:`pinball_reward`;
- the shaping of ``SubgoalShaping``: a ``RadiusAchiever`` hit test, :func:`advance_subgoals`
  (paths and partial orders), the counter / naive / transition potentials and
  :func:`shaping_term`;
- the features of ``FourierBasis`` (``cos(pi c . s~)`` for every ``c``, computed as the real part
  of a product of per-dim complex exponentials, in float64: within 1e-12 of the float64 basis);
- the softmax actor's sample (inverse CDF of ``softmax(logits)`` from one uniform: the same
  distribution as the Gumbel-max sample of the torch kernel);
- the update of :func:`linear_actor_critic_gradients` and SGD (``p -= lr * grad``, computed from
  the parameters before the step, as ``ActorCriticLoss``).

Each piece is a scalar ``@njit`` twin that lives beside its torch version (``envs/pinball.py``,
``shaping/``, ``agents/``), and ``tests/test_scalar_rules.py`` checks each pair;
``tests/test_kernel_stepwise.py`` compares this whole kernel with ``kernel=torch`` step by step
on scheduled actions, shaping on. The random
numbers are drawn with torch for each block (the env's generator for the action noise, the
global generator for the policy), so a checkpoint (the torch RNG states, taken between blocks)
resumes bit-identically; ``K`` is a function of the number of runs still learning only.
The outcome is the same as ``kernel=torch`` in distribution, not bit for bit (float64 features
instead of float32 ones, another sampler).
"""
from __future__ import annotations

import math

import numpy as np
import torch

from srs_torchrl.agents.fourier import fourier_features
from srs_torchrl.agents.linear_actor_critic import LinearACRates, ac_update, softmax_sample
from srs_torchrl.agents.sarsa_loss import td0_target_one
from srs_torchrl.envs.pinball import executed_action_one, pinball_reward_one
from srs_torchrl.envs.pinball_numba import ball_step
from srs_torchrl.jit import njit, numba_available
from srs_torchrl.shaping.achievers import radius_hit_one
from srs_torchrl.shaping.potentials import potential_one
from srs_torchrl.shaping.transform import advance_one, may_count_one, shaping_term_one
from srs_torchrl.training.domains.pinball.arrays import (  # noqa: F401  (the kernel's argument types)
    ACDraws, ACLoop, FourierStart, PinballPhysics, RadiusShaping,
)
from srs_torchrl.training.engines.kernel_out import (
    OUT_BATCHED, OUT_EPISODES, OUT_STEPS, OUT_TD_SUM, record_failure,
)
from srs_torchrl.training.episode_log import write_episode

__all__ = ["block_steps", "ac_block", "numba_kernel_unsupported", "start_actions", "ERROR_NAMES", "ACLoop",
           "ACDraws", "PinballPhysics", "RadiusShaping", "FourierStart", "LinearACRates"]

#: Error codes the kernel reports (0: none): the NaN stop's value names.
#: 4: the weights, made non-finite by the update of the step before (named as the Collector engine names them).
ERROR_NAMES = {1: "reward", 2: "td_error", 3: "actor logits", 4: "learner parameter after the update"}
#: Run-steps per block (about): K = clamp(BLOCK_WORK // runs, MIN_K, MAX_K).
BLOCK_WORK, MIN_K, MAX_K = 65536, 32, 4096


def block_steps(active_runs: int) -> int:
    """``K``, the env steps per run of one block: a function of the number of runs still learning
    only (so a resumed job draws the same random numbers); about ``BLOCK_WORK`` run-steps a block,
    so that a few runs left at the end of a job still step in long blocks.

    Examples:
        >>> block_steps(1000), block_steps(10), block_steps(1)
        (65, 4096, 4096)
    """
    return int(min(max(BLOCK_WORK // max(int(active_runs), 1), MIN_K), MAX_K))


def numba_kernel_unsupported(engine) -> str | None:
    """Why the numba kernel cannot run this engine's job (None if it can)."""
    if not numba_available():
        return "numba is not installed"
    if engine.theta.device.type != "cpu" or engine.base.state.device.type != "cpu":
        return "a CUDA job (the numba kernel runs on CPU)"
    if engine.theta.dtype != torch.float32 or engine.w.dtype != torch.float32:
        return "weights other than float32"
    sh, spec = engine.shaping, engine.spec.shaping
    if spec is not None:
        if spec.achiever != "radius":
            return f"the {type(sh.achiever).__name__} (the numba kernel implements the radius achiever)"
        if spec.kind is None:
            return (f"shaping.potential={spec.potential!r} shaping.variant={spec.variant!r} (the numba kernel "
                    "implements the fixed potentials)")
        if sh.num_subgoals > 62:
            return "more than 62 subgoals"
    return None


@njit
def _env_step(ph, px, py, vx, vy, act, u, random_action):  # pragma: no cover - compiled
    """``PinballEnv._step`` of one run: the action noise, the physics, the reward."""
    executed = executed_action_one(act, ph.noise, u, random_action)
    qx, qy, qvx, qvy, reached = ball_step(px, py, vx, vy, executed, ph.effects, ph.bbox, ph.edges, ph.n_edges, ph.r,
                                          ph.tx, ph.ty, ph.tr)
    return qx, qy, qvx, qvy, reached, pinball_reward_one(executed, reached, ph.paper_reward)


@njit
def _shape(sh, e, obs, nd, cnt, pot, reward, reached):  # pragma: no cover - compiled
    """``SubgoalShaping._step`` of one run: the achiever, ``advance_subgoals``, the potential and
    ``shaping_term``; returns the new node, count, Phi and the shaped reward."""
    row = e if sh.centres.shape[0] > 1 else 0
    rrow = e if sh.radius2.shape[0] > 1 else 0
    vrow = e if sh.valid.shape[0] > 1 else 0
    srow = e if sh.successors.shape[0] > 1 else 0
    qrow = e if sh.requires.shape[0] > 1 else 0
    on_sub = False
    first = -1
    for k in range(sh.centres.shape[1]):
        if not sh.valid[vrow, k] or not radius_hit_one(obs, sh.indices, sh.centres, row, k, sh.radius2, rrow):
            continue
        on_sub = True
        if first < 0 and may_count_one(nd, k, sh.partial, sh.requires, sh.successors, qrow, srow):
            first = k
    new_nd, new_cnt = advance_one(nd, cnt, first, sh.partial)
    pot_next = potential_one(sh.pot_kind, sh.eta, new_cnt, on_sub, new_cnt != cnt)
    return new_nd, new_cnt, pot_next, reward + shaping_term_one(pot, pot_next, reached, sh.gamma, sh.zero_terminal)


@njit
def _logits_and_value(th, wv, ph, fnext, col, lg_s, lg_n):  # pragma: no cover - compiled
    """The actor's logits at ``s`` (``lg_s``) and ``s'`` (``lg_n``), and the critic's value at
    ``s`` (column ``col``), in one pass over the features."""
    n_f, n_a = th.shape
    value = 0.0
    if n_a == 5:  # pinball's actions: scalar accumulators (no stores inside the loop)
        s0 = s1 = s2_ = s3 = s4 = 0.0
        n0 = n1 = n2 = n3 = n4 = 0.0
        for f in range(n_f):
            x = ph[f]
            y = fnext[f]
            t0, t1, t2, t3, t4 = th[f, 0], th[f, 1], th[f, 2], th[f, 3], th[f, 4]
            s0 += x * t0
            s1 += x * t1
            s2_ += x * t2
            s3 += x * t3
            s4 += x * t4
            n0 += y * t0
            n1 += y * t1
            n2 += y * t2
            n3 += y * t3
            n4 += y * t4
            value += x * wv[f, col]
        lg_s[0], lg_s[1], lg_s[2], lg_s[3], lg_s[4] = s0, s1, s2_, s3, s4
        lg_n[0], lg_n[1], lg_n[2], lg_n[3], lg_n[4] = n0, n1, n2, n3, n4
    else:
        for b in range(n_a):
            lg_s[b] = 0.0
            lg_n[b] = 0.0
        for f in range(n_f):
            x = ph[f]
            y = fnext[f]
            for b in range(n_a):
                t = th[f, b]
                lg_s[b] += x * t
                lg_n[b] += y * t
            value += x * wv[f, col]
    return value


@njit
def _linear(feat, weight, col):  # pragma: no cover - compiled
    """``feat . weight[:, col]``."""
    v = 0.0
    for f in range(feat.shape[0]):
        v += feat[f] * weight[f, col]
    return v


@njit
def _actor_logits(feat, th, out):  # pragma: no cover - compiled
    """``out = feat . th`` (the actor's logits at a state)."""
    for b in range(th.shape[1]):
        out[b] = 0.0
    for f in range(feat.shape[0]):
        x = feat[f]
        for b in range(th.shape[1]):
            out[b] += x * th[f, b]


@njit
def _first_nonfinite(shaped, td, lg_s):  # pragma: no cover - compiled
    """``(code, value)`` of :data:`ERROR_NAMES` for the first non-finite of reward, TD error,
    actor logits (the last non-finite logit's value), or ``(0, 0.0)``."""
    if not math.isfinite(shaped):
        return 1, np.float64(shaped)
    if not math.isfinite(td):
        return 2, td
    code, value = 0, 0.0
    for b in range(lg_s.shape[0]):
        if not math.isfinite(lg_s[b]):
            code, value = 3, lg_s[b]
    return code, value


@njit
def _first_nonfinite_weight(th, wv):  # pragma: no cover - compiled
    """The first non-finite weight of one run (the actor's, then the critic's, in memory order), or ``(False, 0.0)``."""
    for f in range(th.shape[0]):
        for b in range(th.shape[1]):
            if not math.isfinite(th[f, b]):
                return True, th[f, b]
    for f in range(wv.shape[0]):
        for b in range(wv.shape[1]):
            if not math.isfinite(wv[f, b]):
                return True, wv[f, b]
    return False, 0.0


@njit
def ac_block(K, budget, lp, rc, dr, phys, sh, basis, rates, log, out):  # pragma: no cover - compiled
    """``K`` env steps (fewer where a run gets its budget) of every run ``lp.idx[i]``, in place.

    Per run and step, as ``FusedActorCriticEngine`` with ``kernel=torch`` (see the module
    docstring): executed action, physics, reward, time limit, shaping, the next actions (``a'``
    at the stream's next state, a fresh one at ``s'`` after a truncation), the update, the
    episode log and the reset. ``out``: the layout of :mod:`.kernel_out` (a non-finite reward,
    TD error or logit stops its run before the step is applied).
    """
    m = lp.idx.shape[0]
    n_f = lp.feat.shape[1]
    n_a = lp.theta.shape[2]
    fnext = np.empty(n_f)
    re, im, re2, im2 = np.empty(n_f), np.empty(n_f), np.empty(n_f), np.empty(n_f)
    pc, ps = np.empty(basis.order + 1), np.empty(basis.order + 1)
    lg_s = np.empty(n_a)
    lg_n = np.empty(n_a)
    lg_st = np.empty(n_a)
    tmp = np.empty(n_a)
    s2 = np.empty(4)
    env_steps = 0
    ended = 0
    td_sum = 0.0
    max_j = 0
    limit = K
    f32 = np.float32
    for ri in range(m):
        e = lp.idx[ri]
        th = lp.theta[e]
        wv = lp.w[e]
        ph = lp.feat[ri]
        px, py, vx, vy = lp.s[ri, 0], lp.s[ri, 1], lp.s[ri, 2], lp.s[ri, 3]
        act = lp.a[ri]
        nd, cnt, pot = rc.node[ri], rc.count[ri], rc.phi[ri]
        st, ret, env_ret, done_eps = rc.steps[ri], rc.ep_ret[ri], rc.ep_env_ret[ri], rc.episodes_done[ri]
        run_steps = 0
        for j in range(limit):
            if done_eps >= budget:
                break
            # -- the env step: noise, physics, reward, time limit --------------------------------
            u = dr.u_noise[ri, j] if phys.noise > 0.0 else 1.0
            rand = dr.rand_act[ri, j] if u < phys.noise else 0
            qx, qy, qvx, qvy, reached, reward = _env_step(phys, px, py, vx, vy, act, u, rand)
            st += 1
            truncated = (not reached) and phys.max_steps > 0 and st >= phys.max_steps
            done = reached or truncated
            s2[0], s2[1], s2[2], s2[3] = qx, qy, qvx, qvy
            # -- the shaping ---------------------------------------------------------------------
            shaped = reward
            new_nd, new_cnt, pot_next = nd, cnt, pot
            if sh.on:
                new_nd, new_cnt, pot_next, shaped = _shape(sh, e, s2, nd, cnt, pot, reward, reached)
            # -- the learner: features, a' (stream) and a fresh a' (truncation), the update --------
            fourier_features(s2, basis.low, basis.scale, basis.order, fnext, re, im, re2, im2, pc, ps)
            value = _logits_and_value(th, wv, ph, fnext, act if rates.paper else 0, lg_s, lg_n)
            if done:  # the stream's next state is the reset state
                _actor_logits(basis.start_feat, th, lg_st)
                a_next = softmax_sample(lg_st, dr.u_pol[ri, j, 0], tmp)
            else:
                a_next = softmax_sample(lg_n, dr.u_pol[ri, j, 0], tmp)
            a_prime = softmax_sample(lg_n, dr.u_pol[ri, j, 1], tmp) if truncated else a_next
            v_next = _linear(fnext, wv, a_prime if rates.paper else 0)
            code, bad = _first_nonfinite(shaped, td0_target_one(shaped, v_next, reached, rates.gamma) - value, lg_s)
            if code != 0:
                # Weights made non-finite by the update of step j - 1 show here, in this step's
                # logits or TD error: the failure is that update's (the Collector engine checks
                # the weights after each update), so it is named at step j - 1.
                weights_bad, w_bad = _first_nonfinite_weight(th, wv)
                if weights_bad:
                    limit = record_failure(out, 4, ri, j - 1, w_bad)
                else:
                    limit = record_failure(out, code, ri, j, bad)
                break
            td = ac_update(th, wv, ph, act, a_prime, lg_s, tmp, value, v_next, shaped, reached, rates)
            td_sum += abs(td)
            env_steps += 1
            run_steps += 1
            ret = ret + shaped
            env_ret = env_ret + reward
            if done:
                write_episode(log, e, done_eps, st, reached, env_ret, ret, new_cnt if sh.on else 0)
                done_eps += 1
                ended += 1
                st = 0
                ret = f32(0.0)
                env_ret = f32(0.0)
                if sh.on:
                    nd, cnt, pot = sh.node0[e], sh.count0[e], sh.phi0[e]
                else:
                    nd, cnt, pot = 0, 0, pot_next
                px, py, vx, vy = basis.start_state[0], basis.start_state[1], basis.start_state[2], basis.start_state[3]
                for f in range(n_f):
                    ph[f] = basis.start_feat[f]
            else:
                nd, cnt, pot = new_nd, new_cnt, pot_next
                px, py, vx, vy = qx, qy, qvx, qvy
                for f in range(n_f):
                    ph[f] = fnext[f]
            act = a_next
        lp.s[ri, 0], lp.s[ri, 1], lp.s[ri, 2], lp.s[ri, 3] = px, py, vx, vy
        lp.a[ri] = act
        rc.node[ri], rc.count[ri], rc.phi[ri] = nd, cnt, pot
        rc.steps[ri], rc.ep_ret[ri], rc.ep_env_ret[ri], rc.episodes_done[ri] = st, ret, env_ret, done_eps
        if run_steps > max_j:
            max_j = run_steps
    out[OUT_STEPS] += env_steps
    out[OUT_EPISODES] += ended
    out[OUT_TD_SUM] += td_sum
    out[OUT_BATCHED] = max_j


@njit
def start_actions(idx, theta, feat, u, a, tmp):  # pragma: no cover - compiled
    """``a[r]`` drawn from the actor at features ``feat[r]`` with the uniform ``u[r]`` (a job's first actions)."""
    lg = np.empty(theta.shape[2])
    for ri in range(idx.shape[0]):
        _actor_logits(feat[ri], theta[idx[ri]], lg)
        a[ri] = softmax_sample(lg, u[ri], tmp)
