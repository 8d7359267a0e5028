"""The Fourier basis against a direct computation of its definition."""
from __future__ import annotations

import itertools
import math

import pytest
import torch

from srs_torchrl.agents import FourierBasis

LOW, HIGH = [0.0, 0.0, -2.0, -2.0], [1.0, 1.0, 2.0, 2.0]  # pinball's bounds


def direct(state, low, high, order):
    """phi_c(s) = cos(pi * sum_i c_i (s_i - low_i) / (high_i - low_i)), c over {0..order}^d in order."""
    out = []
    for c in itertools.product(range(order + 1), repeat=len(low)):
        arg = sum(ci * (si - lo) / (hi - lo) for ci, si, lo, hi in zip(c, state, low, high))
        out.append(math.cos(math.pi * arg))
    return out


def test_order_3_on_pinball_is_256_features_equal_to_the_definition():
    basis = FourierBasis(LOW, HIGH, order=3)
    assert basis.num_features == 256 and basis.state_dim == 4
    g = torch.Generator().manual_seed(0)
    states = torch.rand(20, 4, generator=g, dtype=torch.float64) * (torch.tensor(HIGH) - torch.tensor(LOW)) + \
        torch.tensor(LOW, dtype=torch.float64)
    states[0] = torch.tensor([0.2, 0.9, 0.0, 0.0])  # the start
    states[1] = torch.tensor(HIGH)
    phi = basis(states)
    assert phi.shape == (20, 256) and phi.dtype == torch.float32
    expected = torch.tensor([direct(s, LOW, HIGH, 3) for s in states.tolist()], dtype=torch.float32)
    assert torch.allclose(phi, expected, atol=2e-5)  # float32 cosines of arguments up to 12 pi
    exact = FourierBasis(LOW, HIGH, order=3, dtype=torch.float64)(states)
    assert torch.allclose(exact, expected.new_tensor([direct(s, LOW, HIGH, 3) for s in states.tolist()],
                                                     dtype=torch.float64), atol=1e-12)
    assert torch.all(phi[:, 0] == 1.0)  # c = 0 comes first: the constant feature
    assert torch.allclose(phi[1], torch.tensor([(-1.0) ** sum(c) for c in itertools.product(range(4), repeat=4)]))


def test_coefficients_are_lexicographic_and_batch_dims_are_kept():
    basis = FourierBasis([0.0, 0.0], [1.0, 1.0], order=2, dtype=torch.float64)
    assert basis.coefficients.tolist() == [[a, b] for a in range(3) for b in range(3)]
    s = torch.rand(3, 5, 2, dtype=torch.float64)
    phi = basis(s)
    assert phi.shape == (3, 5, 9) and phi.dtype == torch.float64
    assert torch.allclose(phi[1, 2], torch.tensor(direct(s[1, 2].tolist(), [0, 0], [1, 1], 2), dtype=torch.float64))


def test_order_zero_is_the_constant():
    phi = FourierBasis([0.0], [1.0], order=0)(torch.rand(4, 1))
    assert phi.shape == (4, 1) and torch.all(phi == 1.0)


@pytest.mark.parametrize(
    "low,high,order,match",
    [([0.0, 0.0], [1.0, 0.0], 3, "high > low"), ([0.0], [1.0, 1.0], 3, "same shape"), ([0.0], [1.0], -1, "order"),
     ([0.0], [float("inf")], 1, "finite"), ([0.0], [1.0], 1.5, "order")],
)
def test_bad_arguments(low, high, order, match):
    with pytest.raises(ValueError, match=match):
        FourierBasis(low, high, order)


def test_wrong_state_dim():
    with pytest.raises(ValueError, match="3 dims"):
        FourierBasis(LOW, HIGH, 1)(torch.zeros(2, 3))
