"""Each scalar ``@njit`` twin against its torch rule, on the same inputs (issue 25).

The compiled kernels are composed of these twins (``domains/fourrooms/kernel.py``, ``domains/pinball/kernel.py``); each
lives beside the torch function it stands for. The shaping pairs run with shaping on: every
fixed potential, ordered and partially ordered series, both terminal potentials, for pinball's
radius achiever and for four-rooms' lookup tables.
"""
from __future__ import annotations

import numpy as np
import pytest
import torch

from srs_torchrl.agents.qtable import gumbel_argmax, gumbel_max, gumbel_noise
from srs_torchrl.agents.sarsa_loss import sgd_step_one, td0_target, td0_target_one
from srs_torchrl.envs.fourrooms import FOURROOMS_LAYOUT, fourrooms_move, fourrooms_move_one, parse_layout
from srs_torchrl.envs.pinball import executed_action, executed_action_one, pinball_reward, pinball_reward_one
from srs_torchrl.jit import numba_available
from srs_torchrl.shaping import SubgoalSeries, SubgoalShaping, make_achiever, make_potential
from srs_torchrl.shaping.potentials import POTENTIAL_KINDS
from srs_torchrl.shaping.transform import advance_subgoals, lookup_step_one, shaping_term, shaping_term_one
from srs_torchrl.training.domains.pinball import kernel as nk
from srs_torchrl.training.domains.fourrooms.kernel import LookupTables, torch_add_fuses
from srs_torchrl.training.episode_log import EpisodeLog, write_episode

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not installed")
N = 400


def gen(seed=0):
    return torch.Generator().manual_seed(seed)


@pytest.mark.parametrize("slip", [0.0, 1 / 3])
def test_fourrooms_move(slip):
    _, table, _ = parse_layout(FOURROOMS_LAYOUT)
    g = gen()
    s, a = torch.randint(0, table.shape[0], (N,), generator=g), torch.randint(0, 4, (N,), generator=g)
    u, shift = torch.rand(N, generator=g), torch.randint(1, 4, (N,), generator=g)
    want = fourrooms_move(table, s, a, slip, u, shift)
    t = table.numpy()
    got = [fourrooms_move_one(t, int(s[i]), int(a[i]), float(np.float32(slip)), u[i].numpy()[()], int(shift[i]))
           for i in range(N)]
    assert want.tolist() == got


@pytest.mark.parametrize("noise", [0.0, 0.1])
@pytest.mark.parametrize("mode", ["paper", "goal_only"])
def test_pinball_noise_and_reward(noise, mode):
    g = gen()
    a, rand = torch.randint(0, 5, (N,), generator=g), torch.randint(0, 5, (N,), generator=g)
    u, reached = torch.rand(N, generator=g, dtype=torch.float64), torch.rand(N, generator=g) < 0.2
    ex = executed_action(a, noise, u, rand)
    assert ex.tolist() == [executed_action_one(int(a[i]), noise, float(u[i]), int(rand[i])) for i in range(N)]
    want = pinball_reward(ex, reached, mode)
    got = np.array([pinball_reward_one(int(ex[i]), bool(reached[i]), mode == "paper") for i in range(N)])
    assert np.array_equal(want.numpy(), got.astype(np.float32)) and np.array_equal(got, got.astype(np.float32))


@pytest.mark.parametrize("zero", [True, False])
def test_shaping_term(zero):
    g = gen()
    phi, phi2 = torch.randn(N, generator=g) * 100, torch.randn(N, generator=g) * 100
    term = torch.rand(N, generator=g) < 0.3
    want = shaping_term(phi, phi2, term, 0.99, "zero" if zero else "authors")
    got = np.array([shaping_term_one(phi[i].numpy()[()], phi2[i].numpy()[()], bool(term[i]), 0.99, zero) for i in range(N)])
    assert np.array_equal(want.numpy(), got)


def test_gumbel_draw():
    g = gen()
    q, u = torch.randn(N, 4, generator=g), torch.rand(N, 4, generator=g)
    want = gumbel_max(q / np.float32(0.3), u.clone())
    noise = gumbel_noise(u.clone()).numpy()
    assert want.tolist() == [gumbel_argmax(q[i].numpy(), np.float32(0.3), noise[i]) for i in range(N)]


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_td_target_and_sgd_step(dtype):
    g = gen()
    r, v, q = (torch.randn(N, generator=g, dtype=dtype) for _ in range(3))
    term = torch.rand(N, generator=g) < 0.3
    gamma = np.float32(0.99) if dtype == torch.float32 else 0.99
    want = td0_target(r, v, term, float(gamma))
    got = np.array([td0_target_one(r[i].numpy()[()], v[i].numpy()[()], bool(term[i]), gamma) for i in range(N)])
    assert np.array_equal(want.numpy(), got)
    if dtype == torch.float32:
        td = want - q
        fused = torch_add_fuses()
        assert np.array_equal(q.add(td, alpha=0.25).numpy(),
                              np.array([sgd_step_one(q[i].numpy()[()], td[i].numpy()[()], 0.25, fused) for i in range(N)]))


def test_episode_write():
    a, b = EpisodeLog(torch.zeros(3, dtype=torch.long), 4), EpisodeLog(torch.zeros(3, dtype=torch.long), 4)
    rows = [(0, 1, 17, True, 1.0, 1.5, 2), (2, 1, 40, False, 0.0, -0.25, 1), (0, 2, 9, True, 1.0, 0.5, 0)]
    for run, ep, steps, term, env_ret, ret, sub in rows:
        a.add(torch.tensor([run]), torch.tensor([ep]), torch.tensor([steps]), torch.tensor([term]),
              torch.tensor([env_ret]), torch.tensor([ret]), torch.tensor([sub]))
        write_episode(b.arrays(), run, ep - 1, steps, term, np.float32(env_ret), np.float32(ret), sub)
    assert torch.equal(a.filled, b.filled) and all(torch.equal(a.data[k], b.data[k]) for k in a.data)


CENTRES = [[0.3, 0.3], [0.5, 0.5], [0.7, 0.3]]
POTENTIALS = [("counter", "paper"), ("naive", "paper"), ("naive", "authors")]


def series(partial: bool) -> SubgoalSeries:
    if partial:
        return SubgoalSeries.partial_order(CENTRES, edges=[(0, 2), (1, 2)])
    return SubgoalSeries.ordered([CENTRES])


def random_states(s: SubgoalSeries, g):
    """Valid (node, count) pairs of the series: any subset (partial) or any path prefix."""
    if s.is_partial_order:
        node = torch.randint(0, 1 << s.num_subgoals, (N,), generator=g)
        count = torch.tensor([bin(int(v)).count("1") for v in node])
    else:
        node = torch.randint(0, s.num_subgoals + 1, (N,), generator=g)
        count = node.clone()
    return node, count


@pytest.mark.parametrize("kind,variant", POTENTIALS)
@pytest.mark.parametrize("partial", [False, True])
@pytest.mark.parametrize("terminal", ["zero", "authors"])
def test_pinball_shaping_step(kind, variant, partial, terminal):
    """The kernel's shaping step (radius hit, advance, potential, shaping term) = the torch rules."""
    s, g = series(partial), gen(1)
    pot = make_potential(kind, 50.0, variant=variant)
    ach = make_achiever("radius", radius=0.1, indices=[0, 1])
    node, count = random_states(s, g)
    obs = torch.tensor(CENTRES, dtype=torch.float64)[torch.randint(0, 3, (N,), generator=g)]
    obs = torch.cat([obs + 0.12 * torch.randn(N, 2, generator=g, dtype=torch.float64),
                     torch.randn(N, 2, generator=g, dtype=torch.float64)], 1)
    phi = pot(count, node, torch.zeros(N, dtype=torch.bool), torch.zeros(N, dtype=torch.bool)).to(torch.float32)
    reward, reached = torch.randn(N, generator=g) * 5, torch.rand(N, generator=g) < 0.3
    hits = ach(obs, s.centres) & s.valid
    new_node, new_count, on_sub = advance_subgoals(hits, node, count, s.successors, s.requires)
    phi2 = pot(new_count, new_node, on_sub, new_count != count).to(torch.float32)
    shaped = reward + shaping_term(phi, phi2, reached, 0.99, terminal)
    requires = s.requires if partial else torch.zeros(1, 1, dtype=torch.int64)
    sh = nk.RadiusShaping(True, s.centres.numpy(), np.full((1, 3), np.float32(0.1) ** 2, np.float32),
                          s.valid.numpy(), s.successors.numpy(), requires.numpy(), partial, np.array([0, 1]),
                          POTENTIAL_KINDS[type(pot).__name__], 50.0, 0.99, terminal == "zero", None, None, None)
    for i in range(N):
        got = nk._shape(sh, 0, obs[i].numpy(), int(node[i]), int(count[i]), phi[i].numpy()[()], reward[i].numpy()[()],
                        bool(reached[i]))
        want = (int(new_node[i]), int(new_count[i]), phi2[i].item(), shaped[i].item())
        assert (int(got[0]), int(got[1]), float(got[2]), float(got[3])) == want, (i, got, want)


@pytest.mark.parametrize("kind,variant", POTENTIALS)
@pytest.mark.parametrize("partial", [False, True])
def test_fourrooms_lookup_step(kind, variant, partial):
    """``lookup_step_one`` on ``SubgoalShaping.lookup_tables`` = the transform's rules (exact achiever)."""
    s = SubgoalSeries.partial_order([[10], [1], [11]], edges=[(0, 2), (1, 2)]) if partial \
        else SubgoalSeries.ordered([[10, 1, 11]])
    pot = make_potential(kind, 0.1, variant=variant)
    t = SubgoalShaping(s, potential=pot)
    tab = t.lookup_tables(torch.arange(104), torch.Size([1]))
    z = np.zeros(1, np.int64)
    lt = LookupTables(True, tab["new_node"].numpy(), tab["advanced"].numpy(), tab["on_subgoal"].numpy(),
                      tab["potential"].numpy(), z, z, z, np.zeros(1, np.float32), True, 0.99)
    g = gen(2)
    node, count = random_states(s, g)
    obs = torch.randint(0, 104, (N,), generator=g)
    obs[: N // 2] = torch.tensor([10, 1, 11])[torch.randint(0, 3, (N // 2,), generator=g)]
    hits = make_achiever("exact")(obs.unsqueeze(-1).float(), s.centres) & s.valid
    new_node, new_count, on_sub = advance_subgoals(hits, node, count, s.successors, s.requires)
    phi2 = pot(new_count, new_node, on_sub, new_count != count).to(torch.float32)
    for i in range(N):
        v, c, p, ok = lookup_step_one(lt, 0, int(node[i]), int(count[i]), int(obs[i]))
        assert ok and (int(v), int(c), float(p)) == (int(new_node[i]), int(new_count[i]), phi2[i].item()), i
