"""The pinball numba kernel against ``kernel=torch``, step by step, shaping on.

Both engines run the same job on scheduled actions: the action noise is off and every draw of
the policy is forced (the torch kernel's ``gumbel_max`` returns the schedule; the numba kernel is
given, for each step, the uniforms whose inverse-CDF sample is the scheduled action). The ball
then takes the same path in both, and after every step the two must agree on the shaping state
(node, count, Phi), the episode log, the ball, and the actor's and critic's weights (to 1e-3
relative: the numba kernel's features are float64, the torch kernel's float32). The schedule
alternates episodes that reach the target (terminations) with random ones cut by the time limit
(truncations), through three subgoal circles on the way: for every potential, ordered and
partially ordered series and both terminal potentials. ``benchmarks/inject_kernel_bugs.py``
injects known bugs into a scratch copy of the package and counts the ones this test catches.
"""
from __future__ import annotations

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

from srs_torchrl.config import register_configs
from srs_torchrl.config_dir import CONF_DIR
from srs_torchrl.envs.pinball_numba import ball_step
from srs_torchrl.shaping.series import SubgoalSeries
from srs_torchrl.training import builders
from srs_torchrl.training.domains.pinball import engine as fused_actor_critic
from srs_torchrl.training.domains.pinball import kernel as nk
from srs_torchrl.training.engines.kernel_out import OUT_ERROR, OUT_SIZE
from srs_torchrl.training.runner import make_engine

register_configs()
pytestmark = pytest.mark.skipif(not nk.numba_available(), reason="numba is not installed")

CENTRES = [[0.45, 0.62], [0.56, 0.42], [0.71, 0.22]]  # on the path of the directed episodes
MAX_STEPS, STEPS, RUNS = 40, 260, 2


def series_patch(partial: bool):
    def read(path, columns, extra=()):
        s = (SubgoalSeries.partial_order(CENTRES, edges=[(0, 2), (1, 2)]) if partial
             else SubgoalSeries.ordered([CENTRES]))
        return s, {"radius": torch.full((1, 3), 0.1)}
    return read


def build(tmp_path, kernel, overrides):
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[
            f"output_dir={tmp_path / kernel}", "progress=false", "logger=none", "env=pinball", "env.map=empty",
            "env.noise=0", f"env.max_steps={MAX_STEPS}", f"runs={RUNS}", "episodes=100", f"kernel={kernel}",
            "agent.actor_lr=0.00002", "agent.critic_lr=0.05", *overrides])
    torch.manual_seed(0)
    engine = make_engine(cfg, builders.build_experiment(cfg))
    assert engine.kernel_name == kernel
    return engine


class Schedule:
    """The actions every policy draw returns: even episodes of a run +x/-y (to the target), odd
    ones any action (cut by the time limit); a fresh a' is another draw."""

    def __init__(self, engine):
        self.engine, self.rng, self.calls = engine, np.random.default_rng(1), []

    def __call__(self, logits, u):
        directed = (self.engine.episodes_done.numpy() % 2 == 0)
        a = np.where(directed, self.rng.choice([0, 1], size=directed.shape), self.rng.integers(0, 5, directed.shape))
        self.calls.append(a)
        return torch.as_tensor(a, dtype=torch.long)


def forcing_u(logits: np.ndarray, action: int) -> float:
    """A uniform whose inverse-CDF sample of ``softmax(logits)`` (``softmax_sample``) is ``action``."""
    w = np.exp(logits - logits.max())
    c = np.concatenate([[0.0], np.cumsum(w)])
    assert (c[action + 1] - c[action]) / c[-1] > 1e-9, "a scheduled action the actor cannot draw: a smaller actor_lr"
    return float((c[action] + c[action + 1]) / 2 / c[-1])


def numba_step(engine, a_next, a_fresh) -> None:
    """One step of every run through ``ac_block``, its two policy draws forced."""
    loop, rc, sh = engine.numba_loop(), engine.numba_counters(), engine._shaping
    m = loop.idx.shape[0]
    u_pol = np.zeros((m, 1, 2))
    n_f = loop.feat.shape[1]
    scratch = [np.empty(n_f) for _ in range(4)] + [np.empty(engine.basis.order + 1) for _ in range(2)]
    for i in range(m):
        th = loop.theta[loop.idx[i]].astype(np.float64)
        px, py, vx, vy = loop.s[i]
        qx, qy, qvx, qvy, reached = ball_step(px, py, vx, vy, int(loop.a[i]), *engine._phys[:8])
        fnext = np.empty(n_f)
        nk.fourier_features(np.array([qx, qy, qvx, qvy]), engine._basis.low, engine._basis.scale,
                            engine._basis.order, fnext, *scratch)
        done = reached or rc.steps[i] + 1 >= MAX_STEPS
        stream = engine._basis.start_feat if done else fnext
        u_pol[i, 0, 0] = forcing_u(stream @ th, int(a_next[i]))
        u_pol[i, 0, 1] = forcing_u(fnext @ th, int(a_fresh[i]))
    out = np.zeros(OUT_SIZE)
    nk.ac_block(1, engine.episodes, loop, rc, nk.ACDraws(np.zeros((m, 0)), np.zeros((m, 0), np.int64), u_pol),
                engine._phys, sh, engine._basis, engine._rates, engine.episode_log.arrays(), out)
    assert out[OUT_ERROR] == 0


@pytest.mark.parametrize("potential", ["hsrs", "nrs_paper", "nrs_authors"])
@pytest.mark.parametrize("partial", [False, True])
@pytest.mark.parametrize("terminal", ["zero", "authors"])
def test_numba_kernel_follows_the_torch_kernel_step_by_step(tmp_path, monkeypatch, potential, partial, terminal):
    monkeypatch.setattr(builders, "read_subgoal_csv", series_patch(partial))
    shaping = {"hsrs": ["shaping=hsrs", "shaping.eta=50"],
               "nrs_paper": ["shaping=nrs", "shaping.eta=50", "shaping.variant=paper"],
               "nrs_authors": ["shaping=nrs", "shaping.eta=50", "shaping.variant=authors"]}[potential]
    overrides = [*shaping, f"shaping.terminal_potential={terminal}", "agent.normalize_step=true"]
    torch_engine = build(tmp_path, "torch", overrides)
    schedule = Schedule(torch_engine)
    monkeypatch.setattr(fused_actor_critic, "gumbel_max", schedule)
    torch_engine._open(None)
    numba_engine = build(tmp_path, "numba", overrides)
    numba_engine._open(None)
    numba_engine.a.copy_(torch.as_tensor(schedule.calls[0]))
    ends, counted = set(), 0
    for t in range(STEPS):
        n_calls = len(schedule.calls)
        assert not torch_engine._iterate()
        torch_engine.stats.iterations += 1
        a_next, a_fresh = schedule.calls[n_calls:n_calls + 2]
        numba_step(numba_engine, a_next, a_fresh)
        te, ne = torch_engine, numba_engine
        where = f"after step {t + 1}"
        assert torch.equal(te.node, ne.node) and torch.equal(te.count, ne.count), where
        torch.testing.assert_close(te.phi, ne.phi, rtol=0, atol=0, msg=where)
        torch.testing.assert_close(te.s.to(torch.float64), ne.s, rtol=1e-12, atol=1e-12, msg=where)
        assert torch.equal(te.a, ne.a) and torch.equal(te.steps, ne.steps), where
        torch.testing.assert_close(te.ep_ret, ne.ep_ret, rtol=1e-4, atol=1e-3, msg=where)
        for name in ("theta", "w"):
            a, b = getattr(te, name).detach(), getattr(ne, name).detach()
            scale = max(a.abs().max().item(), 1e-6)
            assert (a - b).abs().max().item() <= 1e-3 * scale, (where, name, (a - b).abs().max().item(), scale)
        for name, column in te.episode_log.data.items():
            if name in ("steps", "terminated", "subgoals"):
                assert torch.equal(column, ne.episode_log.data[name]), (where, name)
            else:
                torch.testing.assert_close(column, ne.episode_log.data[name], rtol=1e-4, atol=1e-3, msg=where)
        counted = max(counted, int(te.count.max()))
    log = torch_engine.episode_log
    for r in range(RUNS):
        done = int(log.filled[r])
        ends |= {int(x) for x in log.data["terminated"][r, :done]}
    assert ends == {0, 1}, "the schedule must give both terminations and truncations"
    assert int(log.data["subgoals"].max()) >= 2 or counted >= 2, "the subgoals must be reached"
