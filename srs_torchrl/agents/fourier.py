"""The Fourier basis (Konidaris, Osentoski & Thomas 2011) as a reusable module."""
from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import torch
from torch import nn

from srs_torchrl.agents.fixed_order import fixed_order_sum
from srs_torchrl.jit import njit

__all__ = ["FourierBasis", "fourier_features"]


class FourierBasis(nn.Module):
    """Full Fourier basis of a given order: ``phi_c(s) = cos(pi * c . s~)`` for every ``c``.

    The state is scaled into ``[0, 1]`` per dim by the bounds, ``s~ = (s - low) / (high - low)``,
    and ``c`` runs over all integer vectors in ``{0, ..., order}^d`` in lexicographic order
    (the first is ``c = 0``, a constant feature 1): ``(order + 1)^d`` features, 256 for order 3
    on the 4-dim pinball state. States outside the bounds are not clamped (pinball's state never
    leaves them). The scaling is done in float64, the products and cosines in ``dtype`` (float32
    by default: within 1e-5 of the float64 values for order 3, and six times faster on a CPU);
    the module has no parameters, so one instance can feed an actor and a critic.

    Args:
        low: ``[d]`` lower bounds of the state (e.g. the env's observation spec).
        high: ``[d]`` upper bounds, ``high > low``.
        order: the highest frequency per dim, ``>= 0``.
        dtype: dtype of the features.

    Examples:
        >>> basis = FourierBasis(low=[0.0, 0.0, -2.0, -2.0], high=[1.0, 1.0, 2.0, 2.0], order=3)
        >>> basis.num_features
        256
        >>> phi = basis(torch.tensor([[0.2, 0.9, 0.0, 0.0]], dtype=torch.float64))
        >>> phi.shape, phi[0, 0].item()
        (torch.Size([1, 256]), 1.0)
    """

    def __init__(self, low: Sequence[float] | torch.Tensor, high: Sequence[float] | torch.Tensor, order: int = 3,
                 dtype: torch.dtype = torch.float32):
        super().__init__()
        low = torch.as_tensor(low, dtype=torch.float64).flatten()
        high = torch.as_tensor(high, dtype=torch.float64).flatten()
        if low.shape != high.shape or low.numel() == 0:
            raise ValueError(f"low and high must be non-empty and of the same shape, got {tuple(low.shape)} "
                             f"and {tuple(high.shape)}")
        if not (torch.isfinite(low).all() and torch.isfinite(high).all()):
            raise ValueError(f"bounds must be finite, got low={low.tolist()} high={high.tolist()}")
        if not (high > low).all():
            raise ValueError(f"every bound needs high > low, got low={low.tolist()} high={high.tolist()}")
        if int(order) != order or order < 0:
            raise ValueError(f"order={order} must be an integer >= 0")
        self.order = int(order)
        self.dtype = dtype
        d = low.numel()
        coefficients = torch.tensor(list(itertools.product(range(self.order + 1), repeat=d)), dtype=torch.float64)
        self.register_buffer("low", low)
        self.register_buffer("scale", 1.0 / (high - low))
        self.register_buffer("coefficients", coefficients.reshape(-1, d))  # [F, d]
        # [d, F] in the features' dtype, contiguous, for forward (not saved: derived from `coefficients`);
        # the product with the transposed view instead takes 3x longer (3.4 vs 1.1 ms for 1000 states)
        self.register_buffer("_coefficients_t", coefficients.reshape(-1, d).T.to(dtype).contiguous(),
                             persistent=False)

    @property
    def state_dim(self) -> int:
        return self.low.numel()

    @property
    def num_features(self) -> int:
        return self.coefficients.shape[0]

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        """``[..., d]`` states -> ``[..., F]`` features."""
        if state.shape[-1] != self.state_dim:
            raise ValueError(f"state has {state.shape[-1]} dims, the basis expects {self.state_dim}")
        scaled = ((state.to(torch.float64) - self.low) * self.scale).to(self.dtype)
        # c . s~ as products summed in a fixed order (fixed_order_sum), not a matmul: a BLAS
        # kernel's rounding may depend on the row's place and address in the batch (issue 21), and
        # the fused engine steps a shrinking batch of runs that must match the Collector's.
        out = fixed_order_sum(scaled.unsqueeze(-1) * self._coefficients_t, dim=-2)  # [..., d, F] summed over d
        return torch.cos(math.pi * out)

    def extra_repr(self) -> str:
        return f"state_dim={self.state_dim}, order={self.order}, num_features={self.num_features}"


@njit
def fourier_features(s, low, scale, order, out, re, im, re2, im2, pc, ps):  # pragma: no cover - compiled
    """The numba twin of :class:`FourierBasis` for one state, float64: ``out[i] = cos(pi * c_i . s~)``, ``s~ = (s - low) * scale``, ``c_i`` in lexicographic order
    (``FourierBasis``): the real part of ``prod_j exp(i pi c_ij s~_j)``, built one dim at a time."""
    o1 = order + 1
    d = s.shape[0]
    re[0] = 1.0
    im[0] = 0.0
    size = 1
    for j in range(d):
        x = (s[j] - low[j]) * scale[j]
        for k in range(o1):
            pc[k] = math.cos(math.pi * k * x)
            ps[k] = math.sin(math.pi * k * x)
        if j == d - 1:
            for i in range(size):
                for k in range(o1):
                    out[i * o1 + k] = re[i] * pc[k] - im[i] * ps[k]
        else:
            for i in range(size):
                for k in range(o1):
                    re2[i * o1 + k] = re[i] * pc[k] - im[i] * ps[k]
                    im2[i * o1 + k] = re[i] * ps[k] + im[i] * pc[k]
            for i in range(size * o1):
                re[i] = re2[i]
                im[i] = im2[i]
        size *= o1
    if d == 0:
        out[0] = 1.0
