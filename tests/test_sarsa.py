"""SARSA: the loss, one SGD step against a hand-computed tabular update, and the targets."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from srs_torchrl.agents import QTable, SARSALoss, boltzmann_actor


def transition(obs, act, nobs, nact, rew, term, mask=None):
    td = {
        "observation": torch.tensor(obs),
        "action": torch.tensor(act),
        "next": {
            "observation": torch.tensor(nobs),
            "action": torch.tensor(nact),
            "reward": torch.tensor(rew, dtype=torch.float32).unsqueeze(-1),
            "terminated": torch.tensor(term).unsqueeze(-1),
        },
    }
    if mask is not None:
        td["learn_mask"] = torch.tensor(mask)
    return TensorDict(td, batch_size=[len(obs)])


def test_sgd_step_equals_tabular_update_for_every_run():
    torch.manual_seed(0)
    runs, S, A, lr, gamma = 3, 5, 4, 0.25, 0.9
    q = QTable(runs, S, A)
    q.table.data.uniform_(-1, 1)
    before = q.table.detach().clone()
    loss = SARSALoss(q)
    loss.make_value_estimator(gamma=gamma)
    opt = torch.optim.SGD(q.parameters(), lr=lr)
    td = transition([0, 2, 4], [1, 3, 0], [2, 2, 3], [0, 1, 2], [0.0, 1.0, 0.5], [False, False, True])
    opt.zero_grad()
    loss(td)["loss_qvalue"].backward()
    opt.step()
    expected = before.clone()
    for r, (s, a, s2, a2, rew, term) in enumerate([(0, 1, 2, 0, 0.0, False), (2, 3, 2, 1, 1.0, False),
                                                    (4, 0, 3, 2, 0.5, True)]):
        target = rew + (0.0 if term else gamma * before[r, s2, a2].item())
        expected[r, s, a] += lr * (target - before[r, s, a].item())
    assert torch.allclose(q.table.detach(), expected, atol=1e-6)


def test_same_state_twice_in_a_run_is_applied_with_the_pre_update_values():
    # Run 0 in state 2 and run 1 in state 2: tables are separate, so no interference.
    q = QTable(2, 3, 2)
    loss = SARSALoss(q)
    loss.make_value_estimator(gamma=1.0)
    td = transition([2, 2], [0, 0], [1, 1], [0, 0], [1.0, 2.0], [True, True])
    opt = torch.optim.SGD(q.parameters(), lr=0.5)
    loss(td)["loss_qvalue"].backward()
    opt.step()
    assert q.table[0, 2, 0].item() == pytest.approx(0.5) and q.table[1, 2, 0].item() == pytest.approx(1.0)


def test_mask_stops_learning():
    q = QTable(2, 3, 2)
    loss = SARSALoss(q)
    td = transition([0, 0], [0, 0], [1, 1], [0, 0], [1.0, 1.0], [True, True], mask=[True, False])
    opt = torch.optim.SGD(q.parameters(), lr=1.0)
    loss(td)["loss_qvalue"].backward()
    opt.step()
    assert q.table[0, 0, 0].item() == 1.0 and q.table[1, 0, 0].item() == 0.0


def test_expected_and_fresh_targets():
    q = QTable(1, 2, 2)
    q.table.data[0, 1] = torch.tensor([1.0, 3.0])
    temp = 1.0
    pi = torch.softmax(torch.tensor([1.0, 3.0]) / temp, -1)
    td = transition([0], [0], [1], [0], [0.0], [False])
    exp = SARSALoss(q, target="expected", temperature=temp)
    exp.make_value_estimator(gamma=0.5)
    assert exp(td)["target_value"].item() == pytest.approx(0.5 * (pi * torch.tensor([1.0, 3.0])).sum().item())
    sarsa = SARSALoss(q)
    sarsa.make_value_estimator(gamma=0.5)
    assert sarsa(td)["target_value"].item() == pytest.approx(0.5)  # the executed a' = 0
    fresh = SARSALoss(q, target="fresh", temperature=temp)
    fresh.make_value_estimator(gamma=0.5)
    torch.manual_seed(0)
    targets = torch.tensor([fresh(td)["target_value"].item() for _ in range(2000)])
    assert set(targets.unique().tolist()) <= {0.5, 1.5}
    assert (targets == 1.5).double().mean().item() == pytest.approx(pi[1].item(), abs=0.04)


def test_boltzmann_actor_samples_softmax():
    q = QTable(1, 1, 3)
    q.table.data[0, 0] = torch.tensor([0.0, 0.01, 0.02])
    actor = boltzmann_actor(q, temperature=0.01)
    torch.manual_seed(1)
    td = TensorDict({"observation": torch.zeros(20_000, dtype=torch.long)}, [20_000])
    # one run, many draws: evaluate the same state repeatedly by expanding the table lookup
    q_big = QTable(20_000, 1, 3)
    q_big.table.data[:] = q.table.data
    acts = boltzmann_actor(q_big, temperature=0.01)(td)["action"]
    freq = torch.bincount(acts, minlength=3).double() / acts.numel()
    expected = torch.softmax(torch.tensor([0.0, 1.0, 2.0], dtype=torch.float64), -1)
    assert (freq - expected).abs().max() < 0.015
    assert actor(TensorDict({"observation": torch.tensor([0])}, [1]))["logits"].tolist() == [[0.0, 1.0, 2.0]]


def test_bad_arguments():
    with pytest.raises(ValueError, match="target='q'"):
        SARSALoss(QTable(1, 1, 1), target="q")
    with pytest.raises(ValueError, match="gamma=2"):
        SARSALoss(QTable(1, 1, 1)).make_value_estimator(gamma=2.0)
    with pytest.raises(ValueError, match="temperature=0"):
        boltzmann_actor(QTable(1, 1, 1), temperature=0.0)
