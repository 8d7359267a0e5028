"""Actor-critic: one SGD step on the loss equals the hand-written linear update, for every run."""
from __future__ import annotations

import math

import pytest
import torch
from hydra import compose, initialize_config_dir
from tensordict import TensorDict

from srs_torchrl.agents import ActorCriticLoss, FourierBasis, LinearHead, linear_critic, softmax_actor
from srs_torchrl.config import register_configs
from srs_torchrl.train import CONF_DIR
from srs_torchrl.training.builders import build_experiment

register_configs()
LOW, HIGH = [0.0, 0.0, -2.0, -2.0], [1.0, 1.0, 2.0, 2.0]
R, A = 3, 5


def make(variant="paper", normalize_step=False, order=1, seed=0):
    torch.manual_seed(seed)
    basis = FourierBasis(LOW, HIGH, order)
    f = basis.num_features
    actor_head = LinearHead(R, f, A)
    critic_head = LinearHead(R, f, A if variant == "paper" else 1)
    actor_head.weight.data.uniform_(-1, 1)
    critic_head.weight.data.uniform_(-1, 1)
    actor = softmax_actor(basis, actor_head)
    critic = linear_critic(basis, critic_head, "action_value" if variant == "paper" else "state_value")
    loss = ActorCriticLoss(actor, critic, variant=variant, normalize_step=normalize_step)
    return basis, actor_head, critic_head, loss


def transitions(mask=None):
    g = torch.Generator().manual_seed(1)
    lo, hi = torch.tensor(LOW, dtype=torch.float64), torch.tensor(HIGH, dtype=torch.float64)
    obs = lo + (hi - lo) * torch.rand(R, 4, generator=g, dtype=torch.float64)
    nobs = lo + (hi - lo) * torch.rand(R, 4, generator=g, dtype=torch.float64)
    td = {
        "observation": obs, "action": torch.tensor([1, 4, 0]),
        "next": {"observation": nobs, "action": torch.tensor([3, 2, 2]),
                 "reward": torch.tensor([[-5.0], [-1.0], [10000.0]]),
                 "terminated": torch.tensor([[False], [False], [True]])},  # run 2 reaches the target
    }
    if mask is not None:
        td["learn_mask"] = torch.tensor(mask)
    return TensorDict(td, batch_size=[R])


def hand_update(variant, theta, w, phi, nphi, action, naction, reward, terminated, gamma, lr_a, lr_c, normalize):
    """The textbook one-step actor-critic, written out per run with Python floats."""
    theta, w = theta.double().clone(), w.double().clone()
    phi, nphi = phi.double(), nphi.double()
    for r in range(R):
        a, a2 = int(action[r]), int(naction[r])
        k = 1.0 / phi[r].norm().item() if normalize else 1.0
        if variant == "paper":  # critic Q(s, a) by SARSA; the actor follows Q(s, a)
            q = (w[r, :, a] @ phi[r]).item()
            q_next = 0.0 if terminated[r] else (w[r, :, a2] @ nphi[r]).item()
            delta = reward[r] + gamma * q_next - q
            signal = q
        else:  # critic V(s); the actor follows the TD error
            v = (w[r, :, 0] @ phi[r]).item()
            v_next = 0.0 if terminated[r] else (w[r, :, 0] @ nphi[r]).item()
            delta = reward[r] + gamma * v_next - v
            signal = delta
        logits = [(theta[r, :, b] @ phi[r]).item() for b in range(A)]
        z = sum(math.exp(x - max(logits)) for x in logits)
        pi = [math.exp(x - max(logits)) / z for x in logits]
        new_theta = theta[r].clone()
        for b in range(A):
            new_theta[:, b] += lr_a * k * signal * ((1.0 if b == a else 0.0) - pi[b]) * phi[r]
        col = a if variant == "paper" else 0
        w[r, :, col] += lr_c * k * delta * phi[r]
        theta[r] = new_theta
    return theta, w


@pytest.mark.parametrize("variant", ["paper", "advantage"])
@pytest.mark.parametrize("normalize_step", [False, True])
def test_one_sgd_step_equals_the_hand_update(variant, normalize_step):
    basis, actor_head, critic_head, loss = make(variant, normalize_step)
    gamma, lr_a, lr_c = 0.9, 0.01, 0.03
    loss.make_value_estimator(gamma=gamma)
    td = transitions()
    phi, nphi = basis(td["observation"]), basis(td["next", "observation"])
    expected_theta, expected_w = hand_update(
        variant, actor_head.weight.detach(), critic_head.weight.detach(), phi, nphi, td["action"],
        td["next", "action"], td["next", "reward"].squeeze(-1).tolist(), td["next", "terminated"].squeeze(-1).tolist(),
        gamma, lr_a, lr_c, normalize_step)
    opt = torch.optim.SGD([{"params": actor_head.parameters(), "lr": lr_a},
                           {"params": critic_head.parameters(), "lr": lr_c}])
    out = loss(td)
    assert set(out.keys()) >= {"loss_actor", "loss_critic", "td_error", "target_value"}
    (out["loss_actor"] + out["loss_critic"]).backward()
    opt.step()
    # float32 parameters; the run that hits the target moves by ~lr * 10000
    assert torch.allclose(actor_head.weight.double(), expected_theta, rtol=1e-4, atol=1e-4)
    assert torch.allclose(critic_head.weight.double(), expected_w, rtol=1e-4, atol=1e-4)
    assert not torch.equal(actor_head.weight.double(), expected_theta * 0)  # it did move


def test_order_3_basis_and_the_target():
    basis, _, critic_head, loss = make("paper", order=3)
    assert critic_head.weight.shape == (R, 256, A)
    loss.make_value_estimator(gamma=0.99)
    td = transitions()
    out = loss(td)
    nphi = basis(td["next", "observation"])
    q_next = (critic_head.weight[0, :, 3] @ nphi[0]).item()
    assert out["target_value"][0].item() == pytest.approx(-5.0 + 0.99 * q_next, rel=1e-5)
    assert out["target_value"][2].item() == 10000.0  # terminated: no bootstrap


def test_mask_stops_learning():
    _, actor_head, critic_head, loss = make("paper")
    before = actor_head.weight.detach().clone(), critic_head.weight.detach().clone()
    out = loss(transitions(mask=[True, False, False]))
    (out["loss_actor"] + out["loss_critic"]).backward()
    assert actor_head.weight.grad[1:].abs().max() == 0 and critic_head.weight.grad[1:].abs().max() == 0
    assert actor_head.weight.grad[0].abs().max() > 0 and critic_head.weight.grad[0].abs().max() > 0
    assert out["td_error"][1:].abs().max() == 0
    assert torch.equal(actor_head.weight.detach(), before[0]) and torch.equal(critic_head.weight.detach(), before[1])


def test_several_steps_of_a_run_are_summed():
    _, actor_head, critic_head, loss = make("advantage")
    td = transitions()
    both = torch.stack([td, td], 1)  # [R, 2]: the same transition twice per run
    g1 = torch.autograd.grad(sum(v for k, v in loss(td).items() if k.startswith("loss_")), critic_head.weight)[0]
    g2 = torch.autograd.grad(sum(v for k, v in loss(both).items() if k.startswith("loss_")), critic_head.weight)[0]
    assert torch.allclose(g2, 2 * g1)


def test_errors():
    basis = FourierBasis(LOW, HIGH, 1)
    actor = softmax_actor(basis, LinearHead(R, basis.num_features, A))
    critic = linear_critic(basis, LinearHead(R, basis.num_features, A))
    with pytest.raises(ValueError, match="variant"):
        ActorCriticLoss(actor, critic, variant="reinforce")
    loss = ActorCriticLoss(actor, critic)
    with pytest.raises(ValueError, match="gamma"):
        loss.make_value_estimator(gamma=1.5)
    td = transitions()
    del td["next", "action"]
    with pytest.raises(KeyError, match="next action"):
        loss(td)
    with pytest.raises(ValueError, match="do not match"):
        LinearHead(2, 16, A)(torch.zeros(3, 16))


@pytest.mark.parametrize("variant,out", [("paper", A), ("advantage", 1)])
def test_builder_makes_the_paper_learner(variant, out):
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=["env=pinball", "shaping=none", "runs=2", f"agent.variant={variant}",
                                           "agent.actor_lr=0.5", "output_dir=/tmp/unused"])
    x = build_experiment(cfg)
    actor_w, critic_w = [p for p in x.loss.parameters()]
    assert actor_w.shape == (2, 256, 5) and critic_w.shape == (2, 256, out)
    assert [g["lr"] for g in x.optimizer.param_groups] == [0.5, 0.001]  # the critic at the default lr
    assert x.loss.gamma == 0.99 and x.loss.variant == variant
    td = x.policy(x.env.reset())
    assert td["action"].shape == (2,) and td["logits"].shape == (2, 5)


@pytest.mark.parametrize("steps", [1, 3])
def test_linear_head_gradients(steps):
    head = LinearHead(4, 6, 3).double()
    head.weight.data.normal_()
    x = torch.randn(4, steps, 6, dtype=torch.float64, requires_grad=True)
    out = head(x)
    expected = torch.einsum("rtf,rfa->rta", x, head.weight)
    assert torch.allclose(out, expected)
    g = torch.randn_like(out)
    gx, gw = torch.autograd.grad(out, (x, head.weight), g)
    ex, ew = torch.autograd.grad(expected, (x, head.weight), g)
    assert torch.allclose(gx, ex) and torch.allclose(gw, ew)


@pytest.mark.parametrize("variant,normalize", [("paper", False), ("advantage", True)])
def test_closed_form_gradients_equal_autograd(variant, normalize):
    """The closed-form gradients ActorCriticLoss hands to autograd (and the fused engine applies)
    equal autograd's own through the modules, for a batch of runs and several steps each."""
    from tensordict import TensorDict

    from srs_torchrl.agents import ActorCriticLoss, FourierBasis, LinearHead, linear_critic, softmax_actor

    torch.manual_seed(0)
    basis = FourierBasis([0.0, 0.0], [1.0, 1.0], order=2)
    grads = {}
    for closed in (True, False):
        torch.manual_seed(1)
        actor_head = LinearHead(3, basis.num_features, 4, init=0.0)
        critic_head = LinearHead(3, basis.num_features, 4 if variant == "paper" else 1)
        with torch.no_grad():
            actor_head.weight.normal_(); critic_head.weight.normal_()
        loss = ActorCriticLoss(softmax_actor(basis, actor_head), linear_critic(
            basis, critic_head, "action_value" if variant == "paper" else "state_value"), variant=variant,
            normalize_step=normalize, closed_form=closed)
        loss.make_value_estimator(gamma=0.9)
        td = TensorDict({"observation": torch.rand(3, 2, 2), "action": torch.randint(0, 4, (3, 2)),
                         "learn_mask": torch.tensor([[True, True], [True, False], [False, False]]),
                         "next": {"observation": torch.rand(3, 2, 2), "action": torch.randint(0, 4, (3, 2)),
                                  "reward": torch.randn(3, 2, 1), "terminated": torch.rand(3, 2, 1) < 0.3}}, [3, 2])
        out = loss(td)
        (out["loss_actor"] + out["loss_critic"]).backward()
        grads[closed] = (actor_head.weight.grad.clone(), critic_head.weight.grad.clone(), out["td_error"].clone())
    for a, b in zip(grads[True], grads[False]):
        assert torch.allclose(a, b, atol=1e-5, rtol=1e-5)
    assert grads[True][0].abs().sum() > 0 and (grads[True][0][2] == 0).all()  # a masked run gets no update
