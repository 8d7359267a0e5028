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

Each piece is checked against its torch version in ``tests/test_pinball_kernel.py``. The random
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

from srs_torchrl.envs.pinball_numba import ball_step, numba_available
from srs_torchrl.training.engines.numba_episode_log import write_episode

try:
    from numba import njit
except ImportError:  # pragma: no cover
    njit = None

__all__ = ["block_steps", "fourier_features", "softmax_sample", "ac_update", "ac_block", "numba_kernel_unsupported",
           "ERROR_NAMES", "POTENTIAL_KINDS"]

#: Error codes the kernel reports (0: none): the NaN stop's value names.
ERROR_NAMES = {1: "reward", 2: "td_error", 3: "actor logits"}  # 3: the actor's weights are not finite
#: Potentials the kernel implements, by class name -> code.
POTENTIAL_KINDS = {"CounterPotential": 0, "NaivePotential": 1, "NaiveTransitionPotential": 2}
#: Run-steps per block (about): K = clamp(BLOCK_WORK // runs, MIN_K, MAX_K).
BLOCK_WORK, MIN_K, MAX_K = 65536, 32, 4096
ACC_NONE = 4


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
    if not numba_available() or njit is None:
        return "numba is not installed"
    if engine.theta.device.type != "cpu" or engine.base.state.device.type != "cpu":
        return "a CUDA job (the numba kernel runs on CPU)"
    if engine.theta.dtype != torch.float32 or engine.w.dtype != torch.float32:
        return "weights other than float32"
    sh = engine.shaping
    if sh is not None:
        from srs_torchrl.shaping.achievers import RadiusAchiever

        if type(sh.achiever) is not RadiusAchiever:
            return f"the {type(sh.achiever).__name__} (the numba kernel implements the radius achiever)"
        if type(sh.potential).__name__ not in POTENTIAL_KINDS:
            return f"the {type(sh.potential).__name__} (the numba kernel implements {sorted(POTENTIAL_KINDS)})"
        if sh.num_subgoals > 62:
            return "more than 62 subgoals"
    return None


def _fourier_features(s, low, scale, order, out, re, im, re2, im2, pc, ps):  # pragma: no cover - compiled
    """``out[i] = cos(pi * c_i . s~)``, ``s~ = (s - low) * scale``, ``c_i`` in lexicographic order
    (``FourierBasis``): the real part of ``prod_j exp(i pi c_ij s~_j)``, built one dim at a time."""
    o1 = order + 1
    d = s.shape[0]
    re[0] = 1.0
    im[0] = 0.0
    size = 1
    for j in range(d):
        x = (s[j] - low[j]) * scale[j]
        for k in range(o1):
            pc[k] = math.cos(math.pi * k * x)
            ps[k] = math.sin(math.pi * k * x)
        if j == d - 1:
            for i in range(size):
                for k in range(o1):
                    out[i * o1 + k] = re[i] * pc[k] - im[i] * ps[k]
        else:
            for i in range(size):
                for k in range(o1):
                    re2[i * o1 + k] = re[i] * pc[k] - im[i] * ps[k]
                    im2[i * o1 + k] = re[i] * ps[k] + im[i] * pc[k]
            for i in range(size * o1):
                re[i] = re2[i]
                im[i] = im2[i]
        size *= o1
    if d == 0:
        out[0] = 1.0


def _softmax_weights(logits, out):  # pragma: no cover - compiled
    """``out = exp(logits - max(logits))``; returns their sum (the softmax is ``out / sum``)."""
    n = logits.shape[0]
    mx = logits[0]
    for b in range(1, n):
        if logits[b] > mx:
            mx = logits[b]
    total = 0.0
    for b in range(n):
        out[b] = math.exp(logits[b] - mx)
        total += out[b]
    return total


def _softmax_sample(logits, u, tmp):  # pragma: no cover - compiled
    """An index drawn from ``softmax(logits)`` with the uniform ``u`` in [0, 1) (inverse CDF)."""
    n = logits.shape[0]
    threshold = u * _softmax_weights(logits, tmp)
    c = 0.0
    for b in range(n):
        c += tmp[b]
        if threshold < c:
            return b
    return n - 1


def _ac_update(th, wv, phi, a, a_prime, logits, pi, value, v_next, reward, terminated, gamma, actor_lr, critic_lr,
               paper, normalize):  # pragma: no cover - compiled
    """One run's actor-critic step in place (``linear_actor_critic_gradients`` and SGD); returns the TD error.

    ``logits`` are the actor's at ``s`` (before the step), ``pi`` is scratch, ``value`` the
    critic's ``Q(s, a)`` (``V(s)``: advantage), ``v_next`` its value of ``s'`` (``Q(s', a')``)."""
    n_f, n_a = th.shape
    target = reward + gamma * (0.0 if terminated else v_next)
    td = target - value
    k = 1.0
    if normalize:
        sq = 0.0
        for f in range(n_f):
            sq += phi[f] * phi[f]
        k = 1.0 / max(math.sqrt(sq), 2.2250738585072014e-308)
    signal = value if paper else td
    total = _softmax_weights(logits, pi)
    for b in range(n_a):  # pi becomes -lr * dloss/dlogits = lr k G (1[b = a] - pi_b)
        pi[b] = actor_lr * k * signal * ((1.0 if b == a else 0.0) - pi[b] / total)
    dq = critic_lr * k * td
    col = a if paper else 0
    if n_a == 5:  # pinball's actions: the coefficients in registers
        c0, c1, c2, c3, c4 = pi[0], pi[1], pi[2], pi[3], pi[4]
        for f in range(n_f):
            x = phi[f]
            th[f, 0] += x * c0
            th[f, 1] += x * c1
            th[f, 2] += x * c2
            th[f, 3] += x * c3
            th[f, 4] += x * c4
            wv[f, col] += x * dq
    else:
        for f in range(n_f):
            x = phi[f]
            for b in range(n_a):
                th[f, b] += x * pi[b]
            wv[f, col] += x * dq
    return td


if njit is not None:
    fourier_features = njit(cache=True, nogil=True)(_fourier_features)
    _softmax_weights = njit(cache=True, nogil=True)(_softmax_weights)  # called by the two below
    softmax_sample = njit(cache=True, nogil=True)(_softmax_sample)
    ac_update = njit(cache=True, nogil=True)(_ac_update)
else:  # pragma: no cover
    fourier_features = softmax_sample = ac_update = None


def _ac_block(K, budget, idx, theta, w, s, a, feat, node, count, phi, steps, ep_ret, ep_env_ret, episodes_done,
              noise, u_noise, rand_act, u_pol,
              effects, bbox, edges, n_edges, r, tx, ty, tr, paper_reward,
              max_steps, shaped_on, centres, radius2, valid, successors, requires, partial, ach_idx, pot_kind, eta,
              sh_gamma, zero_terminal, node0, count0, phi0,
              low, scale, order, start_state, start_feat, gamma, actor_lr, critic_lr, paper, normalize,
              log_steps, log_term, log_env, log_shaped, log_sub, filled, out):  # pragma: no cover - compiled
    """``K`` env steps (fewer where a run gets its budget) of every run ``idx[r]``, in place.

    Per run and step, as ``FusedActorCriticEngine`` with ``kernel=torch`` (see the module
    docstring): executed action, physics, reward, time limit, shaping, the next actions (``a'``
    at the stream's next state, a fresh one at ``s'`` after a truncation), the update, the
    episode log and the reset. ``out``: env steps, episodes ended, sum of |TD error|, then on a
    non-finite reward or TD error (the step is not applied and the kernel returns): its code
    (:data:`ERROR_NAMES`), the run, the value, the run's position; last, the batched steps done
    (the most steps any run made in this block).
    """
    m = idx.shape[0]
    n_f = feat.shape[1]
    n_a = theta.shape[2]
    n_sub = centres.shape[1]
    n_dim = ach_idx.shape[0]
    re = np.empty(n_f)
    im = np.empty(n_f)
    re2 = np.empty(n_f)
    im2 = np.empty(n_f)
    pc = np.empty(order + 1)
    ps = np.empty(order + 1)
    fnext = np.empty(n_f)
    lg_s = np.empty(n_a)
    lg_n = np.empty(n_a)
    lg_st = np.empty(n_a)
    tmp = np.empty(n_a)
    s2 = np.empty(4)
    env_steps = 0
    ended = 0
    td_sum = 0.0
    max_j = 0
    f32 = np.float32
    for ri in range(m):
        e = idx[ri]
        th = theta[e]
        wv = w[e]
        ph = feat[ri]
        row = e if centres.shape[0] > 1 else 0
        rrow = e if radius2.shape[0] > 1 else 0
        vrow = e if valid.shape[0] > 1 else 0
        srow = e if successors.shape[0] > 1 else 0
        qrow = e if requires.shape[0] > 1 else 0
        px, py, vx, vy = s[ri, 0], s[ri, 1], s[ri, 2], s[ri, 3]
        act = a[ri]
        nd, cnt, pot = node[ri], count[ri], phi[ri]
        st, ret, env_ret, done_eps = steps[ri], ep_ret[ri], ep_env_ret[ri], episodes_done[ri]
        run_steps = 0
        for j in range(K):
            if done_eps >= budget:
                break
            # -- the env step: noise, physics, reward, time limit --------------------------------
            executed = act
            if noise > 0.0 and u_noise[ri, j] < noise:
                executed = rand_act[ri, j]
            qx, qy, qvx, qvy, reached = ball_step(px, py, vx, vy, executed, effects, bbox, edges, n_edges, r, tx, ty,
                                                  tr)
            if reached:
                reward = f32(10000.0)
            elif paper_reward:
                reward = f32(-1.0) if executed == ACC_NONE else f32(-5.0)
            else:
                reward = f32(0.0)
            st += 1
            truncated = (not reached) and max_steps > 0 and st >= max_steps
            done = reached or truncated
            # -- the shaping (SubgoalShaping: achiever, advance_subgoals, potential, shaping_term) --
            shaped = reward
            new_nd, new_cnt, pot_next = nd, cnt, pot
            if shaped_on:
                s2[0], s2[1], s2[2], s2[3] = qx, qy, qvx, qvy
                on_sub = False
                first = -1
                for k in range(n_sub):
                    if not valid[vrow, k]:
                        continue
                    d2 = f32(0.0)
                    for q in range(n_dim):
                        diff = f32(s2[ach_idx[q]]) - centres[row, k, q]
                        d2 += diff * diff
                    if not d2 < radius2[rrow, k]:
                        continue
                    on_sub = True
                    if first < 0:
                        if partial:
                            bit = np.int64(1) << k
                            if (nd & bit) == 0 and (nd & requires[qrow, k]) == requires[qrow, k]:
                                first = k
                        elif successors[srow, nd, k + 1]:
                            first = k
                if first >= 0:
                    new_nd = (nd | (np.int64(1) << first)) if partial else first + 1
                    new_cnt = cnt + 1
                if pot_kind == 0:
                    pot_next = f32(eta * f32(new_cnt))
                elif pot_kind == 1:
                    pot_next = f32(eta * (f32(1.0) if on_sub else f32(0.0)))
                else:
                    pot_next = f32(eta * (f32(1.0) if new_cnt != cnt else f32(0.0)))
                phi_end = f32(0.0) if (zero_terminal and reached) else pot_next
                shaped = reward + f32(f32(sh_gamma) * phi_end - pot)
            # -- the learner: features, a' (stream) and a fresh a' (truncation), the update --------
            s2[0], s2[1], s2[2], s2[3] = qx, qy, qvx, qvy
            fourier_features(s2, low, scale, order, fnext, re, im, re2, im2, pc, ps)
            col = act if paper else 0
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
            if done:  # the stream's next state is the reset state
                for b in range(n_a):
                    lg_st[b] = 0.0
                for f in range(n_f):
                    x = start_feat[f]
                    for b in range(n_a):
                        lg_st[b] += x * th[f, b]
                a_next = softmax_sample(lg_st, u_pol[ri, j, 0], tmp)
            else:
                a_next = softmax_sample(lg_n, u_pol[ri, j, 0], tmp)
            a_prime = softmax_sample(lg_n, u_pol[ri, j, 1], tmp) if truncated else a_next
            col2 = a_prime if paper else 0
            v_next = 0.0
            for f in range(n_f):
                v_next += fnext[f] * wv[f, col2]
            if not math.isfinite(shaped):
                out[3], out[4], out[5] = 1.0, e, shaped
                break
            target = shaped + gamma * (0.0 if reached else v_next)
            if not math.isfinite(target - value):
                out[3], out[4], out[5] = 2.0, e, target - value
                break
            bad_logit = 0
            for b in range(n_a):
                if not math.isfinite(lg_s[b]):
                    bad_logit = 1
                    out[5] = lg_s[b]
            if bad_logit:
                out[3], out[4] = 3.0, e
                break
            td = ac_update(th, wv, ph, act, a_prime, lg_s, tmp, value, v_next, shaped, reached, gamma, actor_lr,
                           critic_lr, paper, normalize)
            td_sum += abs(td)
            env_steps += 1
            run_steps += 1
            ret = ret + shaped
            env_ret = env_ret + reward
            if done:
                write_episode(log_steps, log_term, log_env, log_shaped, log_sub, filled, e, done_eps, st, reached,
                              env_ret, ret, new_cnt if shaped_on else 0)
                done_eps += 1
                ended += 1
                st = 0
                ret = f32(0.0)
                env_ret = f32(0.0)
                if shaped_on:
                    nd, cnt, pot = node0[e], count0[e], phi0[e]
                else:
                    nd, cnt, pot = 0, 0, pot_next
                px, py, vx, vy = start_state[0], start_state[1], start_state[2], start_state[3]
                for f in range(n_f):
                    ph[f] = start_feat[f]
            else:
                nd, cnt, pot = new_nd, new_cnt, pot_next
                px, py, vx, vy = qx, qy, qvx, qvy
                for f in range(n_f):
                    ph[f] = fnext[f]
            act = a_next
        s[ri, 0], s[ri, 1], s[ri, 2], s[ri, 3] = px, py, vx, vy
        a[ri] = act
        node[ri], count[ri], phi[ri] = nd, cnt, pot
        steps[ri], ep_ret[ri], ep_env_ret[ri], episodes_done[ri] = st, ret, env_ret, done_eps
        if run_steps > max_j:
            max_j = run_steps
        if out[3] != 0.0:
            out[6] = ri
            break
    out[0] += env_steps
    out[1] += ended
    out[2] += td_sum
    out[7] = max_j


def _start_actions(idx, theta, feat, u, a, tmp):  # pragma: no cover - compiled
    """``a[r]`` drawn from the actor at features ``feat[r]`` with the uniform ``u[r]`` (a job's first actions)."""
    n_f, n_a = theta.shape[1], theta.shape[2]
    lg = np.empty(n_a)
    for ri in range(idx.shape[0]):
        th = theta[idx[ri]]
        for b in range(n_a):
            lg[b] = 0.0
        for f in range(n_f):
            for b in range(n_a):
                lg[b] += feat[ri, f] * th[f, b]
        a[ri] = softmax_sample(lg, u[ri], tmp)


if njit is not None:
    ac_block = njit(cache=True, nogil=True)(_ac_block)
    start_actions = njit(cache=True, nogil=True)(_start_actions)
else:  # pragma: no cover
    ac_block = start_actions = None
