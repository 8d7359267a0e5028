"""Two reference implementations of four-rooms HSRS learning, for the throughput benchmark.

* ``numpy_one_run``: one run at a time, a Python four-rooms env and a numpy softmax SARSA, the
  way the paper's code ran (one learner, one env, a Python loop per step).
* ``fused_torch``: all runs as one batch in plain torch tensors, no TorchRL machinery: the
  practical ceiling of the batched design on this machine.

Both do the same work per env step as ``srs_torchrl.train`` with ``shaping=hsrs``: a Sutton
slip (1/3), the ordered-subgoal counter, the shaped reward, a Boltzmann action and one tabular
SARSA update with the executed next action.
"""
from __future__ import annotations

import time

import numpy as np
import torch

from srs_torchrl.envs import FourRoomsEnv

ENV = FourRoomsEnv(batch_size=[1])
TABLE = ENV.table.numpy()
GOAL, START = ENV.goal, ENV.start
SUBGOALS = (25, 62)


def numpy_one_run(seconds: float, lr=0.01, gamma=0.99, temperature=0.01, eta=0.01, slip=1 / 3,
                  max_steps=1000, seed=0) -> float:
    """Env steps per second of one run learning in a Python loop."""
    rng = np.random.default_rng(seed)
    q = np.zeros((104, 4))
    steps = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        s, c, phi, t = START, 0, 0.0, 0
        p = np.exp((q[s] - q[s].max()) / temperature)
        a = rng.choice(4, p=p / p.sum())
        while True:
            exec_a = (a + rng.integers(1, 4)) % 4 if rng.random() < slip else a
            s2 = TABLE[s, exec_a]
            t += 1
            if c < 2 and s2 == SUBGOALS[c]:
                c += 1
            term = s2 == GOAL
            phi2 = eta * c
            r = (1.0 if term else 0.0) + gamma * (0.0 if term else phi2) - phi
            p = np.exp((q[s2] - q[s2].max()) / temperature)
            a2 = rng.choice(4, p=p / p.sum())
            target = r if term else r + gamma * q[s2, a2]
            q[s, a] += lr * (target - q[s, a])
            steps += 1
            if term or t >= max_steps:
                break
            s, a, phi = s2, a2, phi2
    return steps / (time.perf_counter() - t0)


def fused_torch(runs: int, seconds: float, lr=0.01, gamma=0.99, temperature=0.01, eta=0.01, slip=1 / 3,
                max_steps=1000, seed=0) -> float:
    """Env steps per second of ``runs`` runs stepped and updated as one batch in plain torch."""
    g = torch.Generator().manual_seed(seed)
    table = ENV.table
    sub = torch.tensor(SUBGOALS)
    q = torch.zeros(runs, 104, 4)
    idx = torch.arange(runs)
    s = torch.full((runs,), START)
    c = torch.zeros(runs, dtype=torch.long)
    t = torch.zeros(runs, dtype=torch.long)
    phi = torch.zeros(runs)

    def act(state):
        logits = q[idx, state] / temperature
        return torch.multinomial(torch.softmax(logits, -1), 1, generator=g).squeeze(-1)

    a = act(s)
    steps = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        u = torch.rand(runs, generator=g)
        shift = torch.randint(1, 4, (runs,), generator=g)
        exec_a = torch.where(u < slip, (a + shift) % 4, a)
        s2 = table[s, exec_a]
        t += 1
        hit = (c < 2) & (s2 == sub[c.clamp(max=1)])
        c2 = c + hit.long()
        term = s2 == GOAL
        phi2 = eta * c2.float()
        r = term.float() + gamma * torch.where(term, 0.0, phi2) - phi
        a2 = act(s2)
        trunc = (t >= max_steps) & ~term
        # At a truncation the next action is drawn at s2 as usual: the bootstrap uses Q(s2, a2).
        target = r + gamma * torch.where(term, 0.0, q[idx, s2, a2])
        q[idx, s, a] += lr * (target - q[idx, s, a])
        done = term | trunc
        s = torch.where(done, START, s2)
        c = torch.where(done, 0, c2)
        phi = torch.where(done, 0.0, phi2)
        t = torch.where(done, 0, t)
        a = torch.where(done, act(s), a2)
        steps += runs
    return steps / (time.perf_counter() - t0)


def fused_torch_compiled(runs: int, seconds: float, lr=0.01, gamma=0.99, temperature=0.01, eta=0.01, slip=1 / 3,
                         max_steps=1000, seed=0) -> float:
    """``fused_torch`` with its whole step under ``torch.compile`` (Gumbel-max actions, uniforms drawn
    outside the graph): the compiled fused reference the issue's targets are a ratio of."""
    torch.manual_seed(seed)
    table = ENV.table
    sub = torch.tensor(SUBGOALS)
    q = torch.zeros(runs, 104, 4)
    idx = torch.arange(runs)

    def act(state, u):
        return (q[idx, state] / temperature - torch.log(-torch.log(u.clamp(min=1e-38)))).argmax(-1)

    def step(s, a, c, t, phi, u, shift, u1, u2):
        exec_a = torch.where(u < slip, (a + shift) % 4, a)
        s2 = table[s, exec_a]
        t = t + 1
        hit = (c < 2) & (s2 == sub[c.clamp(max=1)])
        c2 = c + hit.long()
        term = s2 == GOAL
        phi2 = eta * c2.float()
        r = term.float() + gamma * torch.where(term, 0.0, phi2) - phi
        a2 = act(s2, u1)
        trunc = (t >= max_steps) & ~term
        target = r + gamma * torch.where(term, 0.0, q[idx, s2, a2])
        new_q = q[idx, s, a] + lr * (target - q[idx, s, a])
        done = term | trunc
        s_n = torch.where(done, START, s2)
        a_n = torch.where(done, act(s_n, u2), a2)
        return s_n, a_n, torch.where(done, 0, c2), torch.where(done, 0, t), torch.where(done, 0.0, phi2), s, a, new_q

    cstep = torch.compile(step, fullgraph=True)
    s = torch.full((runs,), START)
    a = act(s, torch.rand(runs, 4))
    c = torch.zeros(runs, dtype=torch.long)
    t = torch.zeros(runs, dtype=torch.long)
    phi = torch.zeros(runs)

    def draws():
        return torch.rand(runs), torch.randint(1, 4, (runs,)), torch.rand(runs, 4), torch.rand(runs, 4)

    for _ in range(3):  # compile and warm up outside the clock
        s, a, c, t, phi, s0, a0, new_q = cstep(s, a, c, t, phi, *draws())
        q[idx, s0, a0] = new_q
    steps = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        s, a, c, t, phi, s0, a0, new_q = cstep(s, a, c, t, phi, *draws())
        q[idx, s0, a0] = new_q
        steps += runs
    return steps / (time.perf_counter() - t0)
