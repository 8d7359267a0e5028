"""The numba kernel of the fused pinball engine (``kernel=numba``): each piece against its torch
version, the whole kernel against ``kernel=torch`` in distribution, and the engine's guarantees
(resume bit-identical, the NaN stop, determinism) on it."""
from __future__ import annotations

import math
import signal

import numpy as np
import pytest
import torch
from entrypoints import finished_job, start_and_stop, train
from hydra import compose, initialize_config_dir
from tensordict import TensorDict

from srs_torchrl.agents import ActorCriticLoss, FourierBasis, LinearHead, linear_critic, softmax_actor
from srs_torchrl.agents.fourier import fourier_features
from srs_torchrl.agents.linear_actor_critic import LinearACRates, ac_update, linear_actor_critic_gradients, softmax_sample
from srs_torchrl.config import register_configs
from srs_torchrl.config_dir import CONF_DIR
from srs_torchrl.training.builders import build_experiment
from srs_torchrl.training.checkpoint import Checkpointer, NonFiniteError
from srs_torchrl.training.domains.pinball import kernel as nk
from srs_torchrl.training.runner import make_engine, run_job

register_configs()


def config(tmp_path, *overrides):
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        return compose("config", overrides=[f"output_dir={tmp_path}", "progress=false", "logger=none", "env=pinball",
                                            *overrides])


def features(basis: FourierBasis, state: torch.Tensor) -> np.ndarray:
    f, o = basis.num_features, basis.order
    out, scratch = np.empty(f), [np.empty(f) for _ in range(4)]
    fourier_features(state.double().numpy(), basis.low.numpy(), basis.scale.numpy(), o, out, *scratch,
                        np.empty(o + 1), np.empty(o + 1))
    return out


# -- the pieces against their torch versions ------------------------------------------------------
@pytest.mark.parametrize("order,low,high", [(3, [0.0, 0.0, -2.0, -2.0], [1.0, 1.0, 2.0, 2.0]), (2, [0.0, -1.0], [1.0, 3.0]),
                                            (0, [0.0], [1.0])])
def test_features_match_the_float64_fourier_basis_to_1e_12(order, low, high):
    basis = FourierBasis(low, high, order=order, dtype=torch.float64)
    g = torch.Generator().manual_seed(0)
    lo, hi = torch.tensor(low, dtype=torch.float64), torch.tensor(high, dtype=torch.float64)
    states = lo + (hi - lo) * torch.rand(200, len(low), generator=g, dtype=torch.float64)
    expected = basis(states)
    got = torch.from_numpy(np.stack([features(basis, s) for s in states]))
    assert got.shape == expected.shape
    assert (got - expected).abs().max().item() < 1e-12
    # and the engine's float32 basis (kernel=torch) to float32 precision
    basis32 = FourierBasis(low, high, order=order)
    assert (got - basis32(states).double()).abs().max().item() < 1e-5


def test_the_sampler_draws_softmax_chi_square():
    """200,000 draws from fixed logits; chi-square over the 5 actions (4 degrees of freedom)
    below 18.47, its 0.999 quantile. The uniforms come from a seeded generator: no flakes."""
    logits = np.array([0.3, -1.0, 2.0, 0.0, 0.5])
    p = np.exp(logits - logits.max())
    p /= p.sum()
    u = torch.rand(200_000, generator=torch.Generator().manual_seed(1), dtype=torch.float64).numpy()
    tmp = np.empty(5)
    counts = np.bincount([softmax_sample(logits, x, tmp) for x in u], minlength=5)
    expected = p * u.size
    chi2 = float(((counts - expected) ** 2 / expected).sum())
    assert chi2 < 18.47, (counts, expected)
    assert softmax_sample(logits, 0.0, tmp) == 0 and softmax_sample(logits, 1.0 - 1e-16, tmp) == 4


@pytest.mark.parametrize("variant,normalize,terminated", [("paper", False, False), ("paper", True, True),
                                                           ("advantage", False, False), ("advantage", True, False)])
def test_one_update_matches_the_closed_form_gradients_and_actor_critic_loss_with_sgd(variant, normalize, terminated):
    """One step on float64 weights: the kernel's in-place update equals ``p - lr * grad`` of
    ``linear_actor_critic_gradients``, and ``ActorCriticLoss`` + ``loss.backward()`` + SGD."""
    g = torch.Generator().manual_seed(2)
    basis = FourierBasis([0.0, 0.0, -2.0, -2.0], [1.0, 1.0, 2.0, 2.0], order=3, dtype=torch.float64)
    n_a = 5
    out = n_a if variant == "paper" else 1
    s, s2 = torch.tensor([[0.2, 0.9, 0.1, -0.3]], dtype=torch.float64), torch.tensor([[0.25, 0.8, 0.4, -0.2]],
                                                                                     dtype=torch.float64)
    theta = 0.05 * torch.randn(1, 256, n_a, generator=g, dtype=torch.float64)
    w = 0.05 * torch.randn(1, 256, out, generator=g, dtype=torch.float64)
    a, a2, reward, gamma, lr_a, lr_c = 2, 4, -5.0, 0.99, 0.01, 0.02
    phi, phi2 = basis(s), basis(s2)
    ref = linear_actor_critic_gradients(phi.unsqueeze(1), phi2.unsqueeze(1), theta, w, torch.tensor([[a]]),
                                        torch.tensor([[a2]]), torch.tensor([[reward]], dtype=torch.float64),
                                        torch.tensor([[terminated]]), gamma, variant, normalize)
    th, wv = theta[0].clone().numpy(), w[0].clone().numpy()
    f, f2 = features(basis, s[0]), features(basis, s2[0])
    logits = f @ th
    col, col2 = (a, a2) if variant == "paper" else (0, 0)
    td = ac_update(th, wv, f, a, a2, logits, np.empty(n_a), float(f @ wv[:, col]), float(f2 @ wv[:, col2]), reward,
                   terminated, LinearACRates(gamma, lr_a, lr_c, variant == "paper", normalize))
    assert abs(td - ref["td_error"].item()) < 1e-12
    assert np.abs(th - (theta[0] - lr_a * ref["grad_actor"][0]).numpy()).max() < 1e-12
    assert np.abs(wv - (w[0] - lr_c * ref["grad_critic"][0]).numpy()).max() < 1e-12
    # The TorchRL loss module and an SGD step on the same numbers.
    actor_head, critic_head = LinearHead(1, 256, n_a).double(), LinearHead(1, 256, out).double()
    actor_head.weight.data.copy_(theta)
    critic_head.weight.data.copy_(w)
    loss = ActorCriticLoss(softmax_actor(basis, actor_head), linear_critic(
        basis, critic_head, "action_value" if variant == "paper" else "state_value"), variant=variant,
        normalize_step=normalize)
    loss.make_value_estimator(gamma=gamma)
    opt = torch.optim.SGD([{"params": [actor_head.weight], "lr": lr_a}, {"params": [critic_head.weight], "lr": lr_c}])
    td_in = TensorDict({"observation": s, "action": torch.tensor([a]), "next": {
        "observation": s2, "action": torch.tensor([a2]), "reward": torch.tensor([[reward]]),
        "terminated": torch.tensor([[terminated]])}}, [1])
    losses = loss(td_in)
    (losses["loss_actor"] + losses["loss_critic"]).backward()
    opt.step()
    assert np.abs(th - actor_head.weight.data[0].numpy()).max() < 1e-12
    assert np.abs(wv - critic_head.weight.data[0].numpy()).max() < 1e-12


def test_block_steps_depend_on_the_active_runs_only():
    assert nk.block_steps(1000) * 1000 <= nk.BLOCK_WORK and nk.block_steps(1) == nk.MAX_K
    assert [nk.block_steps(m) for m in (10, 100, 10**6)] == [nk.MAX_K, 655, nk.MIN_K]


# -- the engine's choice of kernel -----------------------------------------------------------------
def test_auto_is_numba_on_cpu_and_torch_where_the_kernel_does_not_apply(tmp_path):
    cfg = config(tmp_path, "runs=1", "episodes=1")
    assert make_engine(cfg, build_experiment(cfg)).kernel_name == "numba"
    cfg = config(tmp_path, "runs=1", "episodes=1", "kernel=torch")
    assert make_engine(cfg, build_experiment(cfg)).kernel_name == "torch"
    box = ["runs=1", "episodes=1", "env.achiever.kind=box", "env.achiever.half_widths=[0.05,0.05]"]
    cfg = config(tmp_path, *box)
    assert make_engine(cfg, build_experiment(cfg)).kernel_name == "torch"
    cfg = config(tmp_path, *box, "kernel=numba")
    with pytest.raises(ValueError, match="kernel=numba cannot run this job: the BoxAchiever"):
        make_engine(cfg, build_experiment(cfg))


# -- the whole kernel against kernel=torch, in distribution -----------------------------------------
SMALL = ["shaping=none", "runs=30", "episodes=8", "env.map=empty", "env.max_steps=1500", "seed=5"]


def _job(tmp_path, kernel):
    cfg = config(tmp_path / kernel, *SMALL, f"kernel={kernel}")
    torch.manual_seed(cfg.seed)
    x = build_experiment(cfg)
    engine = make_engine(cfg, x)
    assert engine.kernel_name == kernel
    log = engine.run()
    steps = log.matrix("steps", 30, 8)
    return {"episode_steps": steps.mean(1), "terminated": log.matrix("terminated", 30, 8).mean(1),
            "critic_bias": engine.w.detach()[:, 0, :].double().mean(1)}  # the constant feature's Q weight


def test_numba_and_torch_kernels_agree_in_distribution(tmp_path):
    """30 independent runs per kernel (empty map, 8 episodes, fixed seeds). Per statistic, the run
    means of the two kernels differ by less than 4 standard errors of the difference (Welch's z,
    runs as the samples): the mean episode length, the fraction of episodes that reached the
    target, and the learned critic weight of the constant feature (what the updates did)."""
    a, b = _job(tmp_path, "numba"), _job(tmp_path, "torch")
    for name in a:
        x, y = a[name], b[name]
        se = math.sqrt(x.var().item() / x.numel() + y.var().item() / y.numel())
        z = abs(x.mean().item() - y.mean().item()) / se
        print(f"{name}: numba {x.mean().item():.4g} torch {y.mean().item():.4g} z {z:.2f}")
        assert z < 4.0, (name, x.mean().item(), y.mean().item(), se)
    assert 0.2 < a["terminated"].mean().item() < 1.0  # episodes end both ways: the statistics are informative
    assert a["critic_bias"].abs().min().item() > 0.1  # every run's critic learned (the weights start at 0)


# -- determinism, resume and the NaN stop on kernel=numba --------------------------------------------
def test_same_seed_same_episodes_another_seed_other_episodes(tmp_path):
    common = ["runs=1", "episodes=3", "env.max_steps=300", "kernel=numba"]
    out = {}
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        run_job(config(tmp_path / name, *common, f"seed={seed}"))
        out[name] = (tmp_path / name / "episodes.csv").read_bytes()
    assert out["a"] == out["b"] and out["a"] != out["c"]


RESUME_JOB = ["env=pinball", "runs=1", "episodes=60", "env.max_steps=1000", "progress=false", "logger=none",
              "kernel=numba"]


@pytest.fixture(scope="module")
def numba_reference(tmp_path_factory):
    return finished_job(tmp_path_factory, *RESUME_JOB)


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT])
def test_stop_then_resume_is_bit_identical_on_the_numba_kernel(numba_reference, tmp_path, sig):
    job = tmp_path / "job"
    p = start_and_stop(job, sig, *RESUME_JOB, "checkpoint_interval_s=0.2", after_s=0.5)
    assert p.returncode == (-signal.SIGKILL if sig == signal.SIGKILL else 130)
    assert not (job / "episodes.csv").exists()
    r = train(*RESUME_JOB, f"resume={job}", f"hydra.run.dir={tmp_path / 'resume_log'}")
    assert r.returncode == 0, r.stderr[-2000:]
    assert (job / "episodes.csv").read_bytes() == (numba_reference / "episodes.csv").read_bytes()


def test_the_nan_stop_names_the_run_before_its_update_and_keeps_the_last_checkpoint(tmp_path):
    cfg = config(tmp_path, "runs=1", "episodes=50", "env.max_steps=300", "kernel=numba")
    torch.manual_seed(0)
    engine = make_engine(cfg, build_experiment(cfg))
    checkpointer = Checkpointer(tmp_path, 0.0)  # a checkpoint after every block
    iterate, calls, before = engine._iterate, [0], {}

    def poisoned():
        calls[0] += 1
        if calls[0] == 3:  # run 4's critic turns NaN before the third block
            engine.w.data[4] = float("nan")
            before["theta"] = engine.theta.detach()[4].clone()
        return iterate()

    engine._iterate = poisoned
    # Non-finite weights are named as what an update left (the last step before the block: the
    # Collector engine checks the weights after each update), not as the TD error they then cause.
    k = nk.block_steps(10)
    with pytest.raises(NonFiniteError, match=rf"non-finite learner parameter after the update \(nan\) at step {2 * k} "
                                             r"of run 4; the last good"):
        engine.run(checkpointer)
    assert torch.equal(engine.theta.detach()[4], before["theta"])  # its update was not applied
    assert checkpointer.load()["stats"]["iterations"] == 2 * nk.block_steps(10)  # batched steps of two blocks


def test_non_finite_values_stop_loudly_through_the_entry_point(tmp_path):
    job = tmp_path / "job"
    r = train("env=pinball", "runs=1", "episodes=5", "env.max_steps=200", "progress=false", "logger=none",
              "agent.lr=1e30", "shaping.eta=1e30", "kernel=numba", f"hydra.run.dir={job}")
    assert r.returncode == 2
    assert "non-finite" in r.stderr and "of run" in r.stderr and "at step" in r.stderr
    assert not (job / "summary.json").exists()
