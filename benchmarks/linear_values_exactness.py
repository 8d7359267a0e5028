"""The options for a per-run linear product that does not depend on the run's batch position.

    python benchmarks/linear_values_exactness.py [--repeats 50]

For the pinball learner's shapes (features ``[R, 256]`` times weights ``[R, 256, 5]``, R = 100 and
1000 runs, float32, one thread) it times each option and checks the property of issue 21: run
0's inputs placed at every position 0..15 of a batch and at every float offset 0..3 of the
buffers give the same bits as run 0 alone. Prints one JSON line per option.

Options: ``bmm`` (MKL's batched sgemm: what the package used), ``float64_bmm`` (the products in
float64, rounded to float32: exact only with high probability, the rounding of a float64 sum that
lies within an ulp of a float32 midpoint may still flip), ``per_run_loop`` (a ``@`` per run),
``tensor_sum`` (broadcast product, ``Tensor.sum``: its order is ATen's implementation detail),
``fixed_order`` (broadcast product, pairwise sum of fixed order: exact by construction,
``srs_torchrl.agents.fixed_order.per_run_matmul``, what the package uses now).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).parent))
from timing import run_header  # noqa: E402

from srs_torchrl.agents.fixed_order import per_run_matmul  # noqa: E402


def bmm(x, w):
    return torch.bmm(x.unsqueeze(1), w).squeeze(1)


def float64_bmm(x, w):
    return torch.bmm(x.double().unsqueeze(1), w.double()).squeeze(1).float()


def per_run_loop(x, w):
    return torch.stack([x[i] @ w[i] for i in range(w.shape[0])])


def tensor_sum(x, w):
    return (x.unsqueeze(-1) * w).sum(-2)


def fixed_order(x, w):
    return per_run_matmul(x.unsqueeze(1), w).squeeze(1)


OPTIONS = (bmm, float64_bmm, per_run_loop, tensor_sum, fixed_order)


def position_independent(fn) -> bool:
    gen = torch.Generator().manual_seed(0)
    x, w = torch.rand(1, 256, generator=gen) * 2 - 1, torch.randn(1, 256, 5, generator=gen) * 0.3
    want = fn(x, w)[0]
    for offset in range(4):
        for pos in range(16):
            xs, ws = torch.rand(16, 256, generator=gen), torch.randn(16, 256, 5, generator=gen)
            xs[pos], ws[pos] = x[0], w[0]
            bx, bw = torch.empty(xs.numel() + offset), torch.empty(ws.numel() + offset)
            bx[offset:].view(16, 256).copy_(xs)
            bw[offset:].view(16, 256, 5).copy_(ws)
            if not torch.equal(fn(bx[offset:].view(16, 256), bw[offset:].view(16, 256, 5))[pos], want):
                return False
    return True


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=50)
    args = p.parse_args()
    torch.set_num_threads(1)
    print(json.dumps(run_header()))
    for fn in OPTIONS:
        row = {"option": fn.__name__, "position_independent": position_independent(fn)}
        for runs in (100, 1000):
            x, w = torch.rand(runs, 256), torch.randn(runs, 256, 5) * 0.1
            fn(x, w)
            n = args.repeats * (10 if runs == 100 else 1)
            t = time.perf_counter()
            for _ in range(n):
                fn(x, w)
            row[f"us_per_call_R{runs}"] = round((time.perf_counter() - t) / n * 1e6, 1)
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
