"""A run's numbers do not depend on where it sits in the batch (issue 21).

The property that failed on an AMD EPYC: ``torch.bmm`` (MKL's batched sgemm) rounded a run's
``[1 x 256] x [256 x 5]`` logits differently at batch positions 3, 7, 11, ..., and the Fourier
features' matmul differed between a one-row and a many-row batch. Each check places one run's
inputs at every position of a batch of other runs, and at every float offset of the buffers, and
requires the same bits as that run alone. The sums are also checked against float64 references.
"""
from __future__ import annotations

import pytest
import torch

from srs_torchrl.agents.fixed_order import fixed_order_sum, per_run_matmul, per_run_outer_sum
from srs_torchrl.agents.fourier import FourierBasis
from srs_torchrl.agents.linear import LinearHead
from srs_torchrl.agents.linear_actor_critic import linear_actor_critic_gradients, linear_values

BATCH = 16  # positions 0..15 cover every address mod 64 bytes of a 5-float row
OFFSETS = range(4)  # the buffers start 0..3 floats after a 64-byte boundary


def _placed(tensor: torch.Tensor, offset: int) -> torch.Tensor:
    """``tensor``'s values in a fresh buffer that starts ``offset`` elements in."""
    buf = torch.empty(tensor.numel() + offset, dtype=tensor.dtype)
    view = buf[offset:].view(tensor.shape)
    view.copy_(tensor)
    return view


def assert_position_independent(fn, inputs: list[torch.Tensor]):
    """``fn(*batch)[p]`` equals ``fn(*one_run)[0]`` bit for bit, for the run placed at every ``p``."""
    alone = [x[:1] for x in inputs]
    want = fn(*alone)
    want = want if isinstance(want, tuple) else (want,)
    gen = torch.Generator().manual_seed(1)
    for offset in OFFSETS:
        for pos in range(BATCH):
            batch = []
            for x in alone:
                others = (torch.rand((BATCH, *x.shape[1:]), generator=gen) * 2 - 1).to(x.dtype)
                others[pos] = x[0]
                batch.append(_placed(others, offset))
            got = fn(*batch)
            got = got if isinstance(got, tuple) else (got,)
            for i, (g, w) in enumerate(zip(got, want)):
                assert torch.equal(g[pos], w[0]), f"output {i} differs at position {pos}, offset {offset}"


def test_linear_values_are_the_same_at_every_batch_position():
    gen = torch.Generator().manual_seed(0)
    features = torch.rand(1, 256, generator=gen) * 2 - 1
    weight = torch.randn(1, 256, 5, generator=gen) * 0.3
    assert_position_independent(linear_values, [features, weight])
    several_steps = torch.rand(1, 3, 256, generator=gen)
    assert_position_independent(linear_values, [several_steps, weight])


def test_the_gradients_are_the_same_at_every_batch_position():
    gen = torch.Generator().manual_seed(0)
    phi, phi2 = torch.rand(1, 1, 256, generator=gen), torch.rand(1, 1, 256, generator=gen)
    theta, w = torch.randn(1, 256, 5, generator=gen), torch.randn(1, 256, 5, generator=gen)

    def grads(phi, phi2, theta, w):
        r = phi.shape[0]
        g = linear_actor_critic_gradients(phi, phi2, theta, w, torch.full((r, 1), 2), torch.full((r, 1), 4),
                                          torch.full((r, 1), 10000.0), torch.zeros(r, 1, dtype=torch.bool), 0.99,
                                          normalize_step=True)
        return g["grad_actor"], g["grad_critic"], g["td_error"], g["logits"]

    assert_position_independent(grads, [phi, phi2, theta, w])
    steps = torch.rand(1, 4, 256, generator=gen), torch.rand(1, 4, 5, generator=gen)
    assert_position_independent(per_run_outer_sum, list(steps))


def test_the_linear_head_forward_and_backward_are_the_same_at_every_batch_position():
    gen = torch.Generator().manual_seed(0)
    features, weight = torch.rand(1, 2, 256, generator=gen), torch.randn(1, 256, 5, generator=gen)
    upstream = torch.randn(1, 2, 5, generator=gen)

    def forward_backward(features, weight, upstream):
        head = LinearHead(features.shape[0], 256, 5)
        head.weight.data.copy_(weight)
        out = head(features)
        (out * upstream).sum().backward()
        return out.detach(), head.weight.grad

    assert_position_independent(forward_backward, [features, weight, upstream])


def test_fourier_features_are_the_same_at_every_batch_position():
    basis = FourierBasis(low=[0.0, 0.0, -2.0, -2.0], high=[1.0, 1.0, 2.0, 2.0], order=3)
    state = torch.tensor([[0.2, 0.9, 0.1, -0.3]], dtype=torch.float64)
    assert_position_independent(basis, [state])
    # against float64: cos(pi c . s~) within float32 rounding of the scaled state and the cosine
    ref = torch.cos(torch.pi * (((state - basis.low) * basis.scale) @ basis.coefficients.T))
    assert torch.allclose(basis(state).double(), ref, atol=5e-6)


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8, 13, 256])
def test_fixed_order_sum_is_a_sum(n):
    x = torch.randn(4, n, 3, dtype=torch.float64)
    assert torch.allclose(fixed_order_sum(x, dim=1), x.sum(1), rtol=1e-12, atol=1e-12)
    assert fixed_order_sum(x, dim=1).shape == (4, 3)


def test_per_run_matmul_is_bmm_up_to_rounding():
    x, w = torch.randn(7, 3, 256), torch.randn(7, 256, 5)
    ref = torch.bmm(x.double(), w.double())
    assert torch.allclose(per_run_matmul(x, w).double(), ref, rtol=1e-5, atol=1e-4)
    assert torch.allclose(per_run_outer_sum(x, w[:, :3]).double(),
                          torch.bmm(x.double().transpose(1, 2), w[:, :3].double()), rtol=1e-5, atol=1e-4)
