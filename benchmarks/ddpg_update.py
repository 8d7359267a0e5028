"""One DDPG gradient step of the Fetch learner: batched runs beside runs one after another, its
GFLOP/s beside the machine's measured matmul peak.

    python benchmarks/ddpg_update.py [--runs 1 4 10] [--batch 256 1536 2048] [--steps 20] [--threads 1]

For each (runs R, batch B): the trainer's update (``BaselinesDDPGLoss`` forward, backward, both
Adam steps) of 3 x 256 actor and critic on FetchPush's sizes (28 inputs, 4 actions), on a fixed
random ``[R, B]`` batch (sampling is ``benchmarks/her_sample.py``'s), timed

* ``batched``: one module of R runs (``RunMLP``'s ``baddbmm`` over ``[R, in, out]`` weights), as the
  trainer runs them;
* ``sequential``: R one-run modules, stepped one after another on their ``[1, B]`` rows;

median ms per step over ``--steps`` steps of each, the two alternated step by step (after 3
warm-up steps each), so that the machine's load hits both alike.
``gflops`` is the step's matmul floating-point operations over the batched step's time, counted
from the layer sizes (per sample: 6 critic and 4 actor forward-equivalents, less the first layers'
unneeded input gradients; elementwise work uncounted), a count checked against
``torch.utils.flop_counter`` on one network's forward and backward; ``peak`` is the best GFLOP/s of
``torch.mm`` on [B, 256] x [256, 256] (the update's own matmul shape) and on 2048^2 squares; ``layer``
compares one hidden layer's ``baddbmm`` over the most runs with a loop of ``addmm``s; ``--profile``
prints where one run's step at the largest batch spends its time.
"""
from __future__ import annotations

import argparse
import json
import statistics
import time

import torch
from tensordict import TensorDict
from timing import run_header
from torch.utils.flop_counter import FlopCounterMode
from torchrl.objectives import ValueEstimators

from srs_torchrl.agents.ddpg import BaselinesDDPGLoss, ddpg_actor, ddpg_critic

OBS, ACT, HIDDEN = 28, 4, [256, 256, 256]


def make_learner(runs: int, seed: int = 0):
    torch.manual_seed(seed)
    actor, critic = ddpg_actor(runs, OBS, ACT, HIDDEN), ddpg_critic(runs, OBS, ACT, HIDDEN)
    loss = BaselinesDDPGLoss(actor, critic, clip_range=(-50.0, 0.0))
    loss.make_value_estimator(ValueEstimators.TD0, gamma=0.98)
    opts = (torch.optim.Adam(loss.actor_network_params.values(True, True), lr=1e-3),
            torch.optim.Adam(loss.value_network_params.values(True, True), lr=1e-3))
    return loss, opts


def make_batch(runs: int, batch: int, seed: int = 1) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    flag = torch.zeros(runs, batch, 1, dtype=torch.bool)
    return TensorDict({
        "observation_norm": torch.randn(runs, batch, OBS, generator=g),
        "action": torch.rand(runs, batch, ACT, generator=g) * 2 - 1,
        "next": {"observation_norm": torch.randn(runs, batch, OBS, generator=g),
                 "reward": -torch.ones(runs, batch, 1), "done": flag, "terminated": flag.clone()},
    }, [runs, batch])


def _mlp_flops(sizes) -> int:
    return sum(2 * i * o for i, o in zip(sizes[:-1], sizes[1:]))


def update_flops(runs: int, batch: int) -> int:
    """Matmul FLOPs of one update: critic forwards on (o, a), on (o', pi'(o')) and on (o, pi(o)); actor
    forwards on o' (target) and o; backward: the value loss's critic (weights, inputs of layers 2+),
    the actor loss's critic (inputs only: its parameters are detached) and the actor (weights,
    inputs of layers 2+)."""
    a_sizes, c_sizes = [OBS, *HIDDEN, ACT], [OBS + ACT, *HIDDEN, 1]
    a, c = _mlp_flops(a_sizes), _mlp_flops(c_sizes)
    a1, c1 = 2 * a_sizes[0] * a_sizes[1], 2 * c_sizes[0] * c_sizes[1]
    return runs * batch * (6 * c + 4 * a - a1 - c1)


def check_flop_formula(batch: int = 64) -> None:
    """One actor network's forward and backward (input without grad) = 3 forwards less the first
    layer's input gradient, by torch's counter: the rule ``update_flops`` is built from."""
    net = ddpg_actor(1, OBS, ACT, HIDDEN).module.net
    x = torch.randn(1, batch, OBS)
    with FlopCounterMode(display=False) as counter:
        net(x).sum().backward()
    sizes = [OBS, *HIDDEN, ACT]
    expect = batch * (3 * _mlp_flops(sizes) - 2 * sizes[0] * sizes[1])
    if counter.get_total_flops() != expect:
        raise AssertionError(f"flop rule: counted {counter.get_total_flops()}, rule {expect}")


def step(loss, opts, td) -> None:
    out = loss(td)
    for o in opts:
        o.zero_grad(set_to_none=True)
    (out["loss_value"] + out["loss_actor"]).backward()
    for o in opts:
        o.step()


def timed(fn, steps: int) -> float:
    for _ in range(3):
        fn()
    times = []
    for _ in range(steps):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1000 * statistics.median(times)


def interleaved(a, b, steps: int) -> tuple[float, float]:
    """Median ms of ``a`` and of ``b`` over ``steps`` calls each, alternated call by call (after 3
    warm-up calls each), so that a change of the machine's load hits both alike."""
    for _ in range(3):
        a()
        b()
    ta, tb = [], []
    for _ in range(steps):
        for fn, times in ((a, ta), (b, tb)):
            t = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t)
    return 1000 * statistics.median(ta), 1000 * statistics.median(tb)


def layer_rows(runs: int, batch: int, steps: int) -> dict:
    """Forward and backward of one hidden layer of ``runs`` runs: ``baddbmm`` over ``[R, 256, 256]``
    weights (``RunMLP``) against a loop of ``runs`` ``addmm``s, median ms, alternated."""
    h = torch.randn(runs, batch, 256, requires_grad=True)
    w = torch.randn(runs, 256, 256, requires_grad=True)
    b = torch.randn(runs, 1, 256, requires_grad=True)
    batched, looped = interleaved(lambda: torch.baddbmm(b, h, w).sum().backward(),
                                  lambda: torch.stack([torch.addmm(b[r], h[r], w[r]) for r in range(runs)])
                                  .sum().backward(), steps)
    return {"runs": runs, "batch": batch, "baddbmm_ms": round(batched, 1), "addmm_loop_ms": round(looped, 1)}


def profile_step(batch: int, steps: int = 5, rows: int = 12) -> str:
    """``torch.profiler``'s table of one-run steps at ``batch``, by operator self time."""
    from torch.profiler import ProfilerActivity, profile

    loss, opts = make_learner(1)
    td = make_batch(1, batch)
    for _ in range(3):
        step(loss, opts, td)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(steps):
            step(loss, opts, td)
    return prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=rows)


def matmul_peak(batch: int, reps: int = 30) -> dict:
    out = {}
    for name, (m, k, n) in {"update_shape": (batch, 256, 256), "square_2048": (2048, 2048, 2048)}.items():
        a, b = torch.randn(m, k), torch.randn(k, n)
        ms = timed(lambda: torch.mm(a, b), reps if name == "update_shape" else 5)
        out[name] = round(2 * m * k * n / (ms / 1000) / 1e9, 1)
    return out


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--runs", type=int, nargs="+", default=[1, 4, 10])
    p.add_argument("--batch", type=int, nargs="+", default=[256, 1536, 2048])
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--profile", action="store_true", help="also print a profile of one run's step at the largest batch")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    check_flop_formula()
    out = {**run_header(), "peak_gflops": {b: matmul_peak(b) for b in args.batch}, "cases": []}
    for batch in args.batch:
        for runs in args.runs:
            loss, opts = make_learner(runs)
            td = make_batch(runs, batch)
            flops = update_flops(runs, batch)
            singles = [make_learner(1, seed=r) for r in range(runs)]
            rows = [td[r:r + 1].clone() for r in range(runs)]

            def sequential():
                for (lo, op), row in zip(singles, rows):
                    step(lo, op, row)

            b_ms, s_ms = interleaved(lambda: step(loss, opts, td), sequential, args.steps)
            out["cases"].append({"runs": runs, "batch": batch, "batched_ms": round(b_ms, 2),
                                 "sequential_ms": round(s_ms, 2), "batched_ms_per_run": round(b_ms / runs, 2),
                                 "sequential_ms_per_run": round(s_ms / runs, 2),
                                 "gflop_per_step": round(flops / 1e9, 3),
                                 "gflops_batched": round(flops / (b_ms / 1000) / 1e9, 1)})
            print(json.dumps(out["cases"][-1]), flush=True)
    out["layer"] = [layer_rows(max(args.runs), b, args.steps) for b in args.batch]
    print(json.dumps(out, indent=1))
    if args.profile:
        print(profile_step(max(args.batch)))


if __name__ == "__main__":
    main()
