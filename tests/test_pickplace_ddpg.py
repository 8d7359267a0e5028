"""DDPG pieces: run-batched networks, the normaliser, Baselines' loss terms, exploration, metrics."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import SoftUpdate, ValueEstimators

from srs_torchrl.agents.ddpg import (
    BaselinesDDPGLoss, ObservationNormalizer, RunMLP, ddpg_actor, ddpg_critic, exploration_policy,
)
from srs_torchrl.metrics.success import epochs_to_success, summarize_success


def test_run_mlp_is_runs_independent_networks():
    torch.manual_seed(0)
    net = RunMLP(runs=3, in_features=4, out_features=2, hidden=(5,))
    x = torch.randn(3, 7, 4)
    y = net(x)
    for r in range(3):  # run r = a plain MLP with run r's weights
        h = torch.relu(x[r] @ net.weights[0][r] + net.biases[0][r])
        torch.testing.assert_close(y[r], h @ net.weights[1][r] + net.biases[1][r])
    torch.testing.assert_close(net(x.reshape(21, 4)), y.reshape(21, 2))  # [R * m] rows are run-major
    y[1].sum().backward()  # run 1's loss touches only run 1's weights
    grads = net.weights[0].grad.flatten(1).abs().sum(-1)
    assert grads[1] > 0 and grads[0] == 0 and grads[2] == 0
    with pytest.raises(ValueError, match="does not split into 3 runs"):
        net(torch.zeros(4, 4))


def test_normalizer_is_baselines_formula_per_run():
    norm = ObservationNormalizer(runs=2, dim=3, norm_eps=0.01, norm_clip=5.0, clip_obs=200.0)
    data = torch.randn(2, 50, 3) * torch.tensor([1.0, 10.0, 0.0]) + torch.tensor([0.0, 5.0, 300.0])
    norm.update(data)
    x = data.clamp(-200, 200).double()
    mean, std = x.mean(1, keepdim=True), (x.var(1, unbiased=False, keepdim=True).clamp_min(1e-4)).sqrt()
    expected = ((x - mean) / std).clamp(-5, 5).float()
    torch.testing.assert_close(norm(data), expected, rtol=1e-4, atol=1e-4)
    assert torch.allclose(norm.std[:, 0, 2], torch.tensor(0.01))  # a constant dim: std = norm_eps
    norm.update(torch.cat([data, data], 1))  # statistics accumulate
    assert norm.count.flatten().tolist() == [150.0, 150.0]


def batch(runs=2, b=4, reward=-1.0, obs=3, act=2):
    return TensorDict({
        "observation_norm": torch.randn(runs, b, obs), "action": torch.rand(runs, b, act) * 2 - 1,
        "next": {"observation_norm": torch.randn(runs, b, obs), "reward": torch.full((runs, b, 1), reward),
                 "done": torch.zeros(runs, b, 1, dtype=torch.bool),
                 "terminated": torch.zeros(runs, b, 1, dtype=torch.bool)},
    }, [runs, b])


def make_loss(clip=(-50.0, 0.0), l2=1.0, runs=2):
    torch.manual_seed(1)
    actor, critic = ddpg_actor(runs, 3, 2, (8, 8)), ddpg_critic(runs, 3, 2, (8, 8))
    loss = BaselinesDDPGLoss(actor, critic, action_l2=l2, max_u=1.0, clip_range=clip)
    loss.make_value_estimator(ValueEstimators.TD0, gamma=0.98)
    return actor, critic, loss


def test_value_target_is_clipped_and_bootstraps_through_truncation():
    actor, critic, loss = make_loss(clip=(-0.5, 0.0))
    td = batch(reward=-1.0)  # r = -1 < -0.5: every target clips to the lower bound
    out = loss(td)
    assert out["target_value"].item() == pytest.approx(-0.5)
    td = batch(reward=5.0)
    assert loss(td)["target_value_max"].item() == pytest.approx(0.0)  # clip_pos_returns
    _, _, free = make_loss(clip=None)
    td = batch(reward=-1.0)
    td["next", "terminated"] = torch.ones(2, 4, 1, dtype=torch.bool)  # terminal: target = r exactly
    assert free(td)["target_value"].item() == pytest.approx(-1.0)


def test_actor_loss_has_the_action_penalty_and_sums_runs():
    actor, critic, loss = make_loss(l2=0.0)
    _, _, penalised = make_loss(l2=1.0)
    td = batch()
    base, pen = loss(td.clone()), penalised(td.clone())
    with torch.no_grad():
        a = actor(td.clone())["action"]
    assert (pen["loss_actor"] - base["loss_actor"]).item() == pytest.approx(
        a.pow(2).mean(-1).mean(-1).sum().item(), rel=1e-5)
    # summed over runs: a 1-run loss on run 0's rows is run 0's part of the 2-run loss
    q = critic(actor(td.clone()))["state_action_value"].squeeze(-1)
    assert base["loss_actor"].item() == pytest.approx((-q).mean(-1).sum().item(), rel=1e-5)


def test_policy_shares_the_trained_parameters_and_soft_update():
    actor, critic, loss = make_loss()
    updater = SoftUpdate(loss, eps=0.95)
    opt = torch.optim.Adam(loss.actor_network_params.values(True, True), lr=0.1)
    td = batch()
    before = actor(td.clone())["action"].clone()
    target_before = loss.target_actor_network_params.clone()
    loss(td)["loss_actor"].backward()
    opt.step()
    assert not torch.allclose(actor(td.clone())["action"], before)  # the acting actor is the trained one
    updater.step()
    for key, new in loss.target_actor_network_params.items(True, True):
        main = loss.actor_network_params.get(key)
        torch.testing.assert_close(new, 0.95 * target_before.get(key) + 0.05 * main)


def test_exploration_noise_and_random_actions_only_when_exploring():
    torch.manual_seed(0)
    norm = ObservationNormalizer(1, 3)
    actor = ddpg_actor(1, 3, 2, (8,))  # zero biases: a zero observation gives the action 0
    spec = Bounded(-1.0, 1.0, shape=(4000, 2))
    td = TensorDict({"observation": torch.zeros(4000, 3)}, [4000])
    explore, greedy = exploration_policy(norm, actor, spec, noise_eps=0.2, random_eps=0.3)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        torch.testing.assert_close(explore(td.clone())["action"], greedy(td.clone())["action"])
    assert greedy(td.clone())["action"].abs().max() == 0
    a = explore(td.clone())["action"]
    assert a.abs().max() <= 1.0
    noise_only, _ = exploration_policy(norm, actor, spec, noise_eps=0.2, random_eps=0.0)
    assert noise_only(td.clone())["action"].std().item() == pytest.approx(0.2, abs=0.01)
    random_only, _ = exploration_policy(norm, actor, spec, noise_eps=0.0, random_eps=0.3)
    share = (random_only(td.clone())["action"] != 0).any(-1).float().mean().item()
    assert share == pytest.approx(0.3, abs=0.03)


def test_epochs_to_success_and_summary():
    rates = torch.tensor([[0.0, 0.25, 0.5, 0.9], [0.0, 0.0, 0.1, 0.2]])
    assert epochs_to_success(rates, [0.2, 0.8]).tolist()[0] == [2.0, 4.0]
    s = summarize_success(rates, torch.tensor([0, 1]), [0.2, 0.4, 0.6, 0.8], asymptotic_window=2)
    t = s["time_to_threshold"]
    assert t["0.2"]["mean"] == 3.0 and t["0.2"]["reached"] == 2
    assert t["0.8"]["never_reached"] == 1 and t["0.8"]["mean_capped"] == 4.0  # (4 + 4) / 2
    assert s["asymptotic_success_rate"]["mean"] == pytest.approx((0.7 + 0.15) / 2)
    assert s["asymptotic_window"] == "last 2 epochs (3-4)"
