"""The four-rooms numba kernel (``kernel=numba``) against its torch version: each rule, then whole jobs.

The numba loop draws the torch kernel's random numbers in the torch kernel's order and rounds
each float32 operation as torch does, so for the SARSA target both kernels (and therefore the
Collector engine, ``test_engines.py``) write the same episodes and Q tables bit for bit. The
expected-SARSA bootstrap sums its softmax in another order: checked in distribution.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from scipy import stats

from srs_torchrl.agents.qtable import gumbel_argmax
from srs_torchrl.agents.sarsa_loss import softmax_mean_one
from srs_torchrl.config import register_configs
from srs_torchrl.config_dir import CONF_DIR
from srs_torchrl.training.builders import build_experiment
from srs_torchrl.training.domains.fourrooms.engine import FusedSARSAEngine
from srs_torchrl.training.domains.fourrooms import kernel as sarsa_numba
from srs_torchrl.training.runner import make_engine, run_job

register_configs()
pytestmark = pytest.mark.skipif(not sarsa_numba.numba_available(), reason="numba is not installed")


def config(tmp_path, *overrides):
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        return compose("config", overrides=[f"output_dir={tmp_path}", "progress=false", "logger=none", *overrides])


# -- the rules, one at a time -----------------------------------------------------------------------
def test_the_action_is_gumbel_max_of_the_logits():
    """gumbel_argmax(q, T, G) against the policy's gumbel_max(q / T, u) with G from the same u."""
    from srs_torchrl.agents.qtable import gumbel_max, gumbel_noise

    g = torch.Generator().manual_seed(0)
    q = torch.randn(5000, 4, generator=g) * 0.01
    q[:100, 1] = q[:100, 2]  # equal values: the first index wins in both
    u = torch.rand(5000, 4, generator=g)
    for temperature in (1.0, 0.01, 1e-7):
        want = gumbel_max(q / temperature, u.clone())
        noise = gumbel_noise(u.clone()).numpy()
        got = [gumbel_argmax(q[i].numpy(), np.float32(temperature), noise[i]) for i in range(5000)]
        assert got == want.tolist()


def test_the_expected_value_is_the_softmax_mean():
    q = torch.tensor([0.5, -0.2, 0.1, 0.3])
    want = (torch.softmax(q.double() / 0.3, -1) * q.double()).sum().item()
    assert softmax_mean_one(q.numpy(), 0.3) == pytest.approx(want, rel=1e-12)


def test_the_shaping_tables_follow_the_transform(tmp_path):
    """SubgoalShaping.lookup_tables against the transform's own step on every (node, state)."""
    x = build_experiment(config(tmp_path, "runs=1", "episodes=1", "shaping=hsrs"))
    sh = next(t for t in x.env.transform if hasattr(t, "lookup_tables"))
    n = x.env.batch_size.numel()
    tab = sh.lookup_tables(torch.arange(104), torch.Size([n]))
    assert tab["new_node"].shape == (n, sh.max_node + 1, 104)  # human series differ per env
    from srs_torchrl.shaping.transform import advance_subgoals

    for s in (0, 25, 51, 62, 77, 103):
        hits = sh.achiever(torch.full((n, 1), s), sh.centres) & sh.valid
        for v in range(sh.max_node + 1):
            node = torch.full((n,), v)
            new_node, new_count, on = advance_subgoals(hits, node, torch.zeros(n, dtype=torch.long), sh.successors)
            assert torch.equal(tab["new_node"][:, v, s], new_node) and torch.equal(tab["advanced"][:, v, s],
                                                                                    new_count != 0)
            assert torch.equal(tab["on_subgoal"][:, s], on)
    k = sh.num_subgoals
    assert tab["potential"][k, k, 0, 0].item() == pytest.approx(k * sh.potential.eta, rel=1e-6)


# -- whole engines ----------------------------------------------------------------------------------
def run_engine(tmp_path, kernel, *overrides):
    cfg = config(tmp_path, *overrides)
    torch.manual_seed(0)
    x = build_experiment(cfg)
    engine = FusedSARSAEngine(x, cfg.episodes, kernel=kernel)
    assert engine.kernel_name == kernel
    log = engine.run()
    return log.columns(), x.loss.qtable.table.detach().clone()


@pytest.mark.parametrize("method", ["hsrs", "nrs", "none", "nrs shaping.variant=authors"])
@pytest.mark.parametrize("slip", ["env.slip=0.3333", "env.slip=0"])
def test_both_kernels_write_the_same_episodes_and_q_values(tmp_path, method, slip):
    """The whole engine, both kernels from the same seed: episodes (ended at the goal and by the
    time limit, runs leaving the batch at different steps) and the learned Q tables, bit for bit."""
    overrides = ["env.goal=40", "env.max_steps=150", "runs=3", "episodes=12", slip, f"shaping={method.split()[0]}",
                 *method.split()[1:]]
    numba_cols, numba_q = run_engine(tmp_path / "n", "numba", *overrides)
    torch_cols, torch_q = run_engine(tmp_path / "t", "torch", *overrides)
    for k in numba_cols:
        assert torch.equal(numba_cols[k], torch_cols[k]), k
    assert torch.equal(numba_q, torch_q)
    assert set(numba_cols["terminated"].tolist()) == {0, 1}  # both ends of an episode occur


def test_the_expected_target_learns_the_same_in_distribution(tmp_path):
    """agent.target=expected on both kernels (the softmax mean is summed in another order, so the
    runs drift apart): per-env mean episode length over all 150 episodes and over the last 50, 40
    envs a kernel. A Welch t-test must not reject at p < 1e-3 (fixed seeds: deterministic)."""
    job = ["experiment=paper_fourrooms_authors", "shaping=hsrs", "agent.target=expected", "runs=4", "episodes=150"]

    def per_env(kernel, seed):
        cfg = config(tmp_path / f"{kernel}{seed}", *job, f"kernel={kernel}", f"seed={seed}")
        run_job(cfg)
        steps = np.loadtxt(tmp_path / f"{kernel}{seed}" / "episodes.csv", delimiter=",", skiprows=1,
                           usecols=3).reshape(40, 150)
        return steps.mean(1), steps[:, -50:].mean(1)

    numba_all, numba_last = per_env("numba", 0)
    torch_all, torch_last = per_env("torch", 1)
    for a, b in ((numba_all, torch_all), (numba_last, torch_last)):
        assert stats.ttest_ind(a, b, equal_var=False).pvalue > 1e-3, (a.mean(), b.mean())
    assert 19 < numba_last.mean() < 40  # it learned (the shortest path is 20 moves)


def test_auto_is_numba_on_cpu_and_torch_under_compile(tmp_path):
    cfg = config(tmp_path, "runs=1", "episodes=2")
    assert make_engine(cfg, build_experiment(cfg)).kernel_name == "numba"
    cfg = config(tmp_path, "runs=1", "episodes=2", "compile=true")
    assert make_engine(cfg, build_experiment(cfg)).kernel_name == "torch"
    cfg = config(tmp_path, "runs=1", "episodes=2", "kernel=numba", "compile=true")
    with pytest.raises(ValueError, match="give kernel=torch"):
        run_job(cfg)
    with pytest.raises(ValueError, match="kernel='fast'"):
        run_job(config(tmp_path, "runs=1", "episodes=2", "kernel=fast"))


def test_a_non_finite_update_stops_before_it_is_applied(tmp_path):
    from srs_torchrl.training.checkpoint import NonFiniteError

    cfg = config(tmp_path, "runs=1", "episodes=5", "agent.lr=1e30", "shaping.eta=1e30")
    x = build_experiment(cfg)
    engine = FusedSARSAEngine(x, cfg.episodes, kernel="numba")
    with pytest.raises(NonFiniteError, match=r"non-finite (td_error|Q value after the update) \(\S+\) at step \d+ of run \d"):
        engine.run()
    assert bool(torch.isfinite(x.loss.qtable.table).all())  # the non-finite update was not written
    assert not math.isnan(engine.episode_log.data["shaped_return"].sum().item())


@pytest.mark.parametrize("kernel", ["numba", "torch"])
def test_a_job_resumed_from_its_state_continues_bit_for_bit(tmp_path, kernel):
    """Stopped after some iterations, its state_dict loaded into a fresh engine, a job ends with
    the episodes of an uninterrupted one (the SIGKILL tests do this through the command line)."""
    overrides = ["env.max_steps=150", "env.goal=40", "runs=2", "episodes=30"]

    def engine():
        cfg = config(tmp_path, *overrides)
        torch.manual_seed(0)
        return FusedSARSAEngine(build_experiment(cfg), cfg.episodes, kernel=kernel)

    full = engine().run().columns()

    class Stop(Exception):
        pass

    e = engine()
    iterate, calls = e._iterate, []

    def stop_after_some():
        calls.append(1)
        if len(calls) > stop:
            raise Stop
        return iterate()

    stop = 20 if kernel == "numba" else 20 * FusedSARSAEngine.BLOCK  # (numba: a call is a block of steps)
    e._iterate = stop_after_some
    with pytest.raises(Stop):
        e.run()
    state = e.state_dict()
    assert 0 < int(state["episode_log"]["filled"].sum()) < 20 * 30
    resumed = engine().run(resume=state).columns()
    for k in full:
        assert torch.equal(full[k], resumed[k]), k
