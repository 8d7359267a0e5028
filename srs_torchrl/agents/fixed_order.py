"""Per-run linear algebra whose result for one run does not depend on the other runs.

The batched learners keep every run in one tensor, and the engines move runs within it (the
fused engine drops finished runs, the collector keeps them in place). A run's numbers must not
depend on where it sits: on an AMD EPYC (AVX2) MKL's batched ``sgemm`` rounds a
``[1 x 256] x [256 x 5]`` product differently when its output row starts at a byte address of
12 mod 16, so ``torch.bmm`` gave a run 1-ulp different logits at batch positions 3, 7, 11, ...
(issue 21; Intel Xeons take another path and hid it). MKL's reproducible mode (``MKL_CBWR``) must
be set before MKL's first call, so a library cannot rely on it.

Here a dot product is an elementwise product followed by a pairwise sum whose order is fixed by
the shape alone: every step is an elementwise IEEE add, rounded once per element whatever the
vector width, the memory offset or the batch, so the result is exact in the sense that matters
(the same bits for the same inputs at any position; no BLAS kernel choice is involved). Measured on the pinball
shapes (``benchmarks/linear_values_exactness.py``, docs/benchmarks.md) it is the fastest of the
exact options: a per-run loop is about 10x slower than ``bmm``, a float64 ``bmm`` rounded to float32
is only probably exact, and ``Tensor.sum``'s order is an implementation detail of ATen.
"""
from __future__ import annotations

import torch

__all__ = ["fixed_order_sum", "per_run_matmul", "per_run_outer_sum"]


def fixed_order_sum(x: torch.Tensor, dim: int) -> torch.Tensor:
    """Sum over ``dim`` by pairwise halving: ``(x[:h] + x[h:2h])`` then the odd last slice appended.

    The order of the additions depends only on ``x.shape[dim]``, so each output element is the
    same function of its own inputs wherever it lies in ``x``.

    Examples:
        >>> fixed_order_sum(torch.tensor([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]), dim=1).tolist()
        [6.0, 15.0]
    """
    dim = dim % x.ndim
    n = x.shape[dim]
    if n == 0:
        return x.sum(dim)
    while n > 1:
        h = n // 2
        head = x.narrow(dim, 0, h) + x.narrow(dim, h, h)
        x = head if n % 2 == 0 else torch.cat([head, x.narrow(dim, 2 * h, 1)], dim)
        n = x.shape[dim]
    return x.squeeze(dim)


def per_run_matmul(x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    """``out[r, t, a] = sum_f x[r, t, f] * w[r, f, a]`` for ``x [R, T, F]`` and ``w [R, F, A]``.

    The same numbers as ``torch.bmm(x, w)`` up to rounding, and the same bits for a run at any
    batch position or memory offset (see the module docstring).

    Examples:
        >>> per_run_matmul(torch.ones(2, 1, 3), torch.ones(2, 3, 4)).shape
        torch.Size([2, 1, 4])
    """
    return fixed_order_sum(x.unsqueeze(-1) * w.unsqueeze(1), dim=2)


def per_run_outer_sum(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """``out[r, f, a] = sum_t x[r, t, f] * y[r, t, a]`` for ``x [R, T, F]`` and ``y [R, T, A]``.

    One step (``T = 1``) is one product per element: a ``bmm`` with an inner dimension of 1 rounds
    each element once, whatever its kernel or alignment, and is about four times faster on a CPU
    than the broadcast product (whose last dim is the 5 actions). More steps are summed in the
    fixed order of :func:`fixed_order_sum`.

    Examples:
        >>> per_run_outer_sum(torch.ones(2, 3, 4), torch.ones(2, 3, 5))[0, 0, 0].item()
        3.0
    """
    if x.shape[1] == 1:
        return torch.bmm(x[:, 0, :, None], y[:, 0, None, :])
    return fixed_order_sum(x.unsqueeze(-1) * y.unsqueeze(2), dim=1)
