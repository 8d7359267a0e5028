"""The four-rooms numba block on the same inputs, in this tree and in the tree before the redesign.

    python benchmarks/fourrooms_block_ab.py capture --out /tmp/blocks.pkl      # this tree: a job's blocks
    python benchmarks/fourrooms_block_ab.py time --blocks /tmp/blocks.pkl      # this tree's kernel
    (cd /work/redesign_base && PYTHONPATH=. python /work/main/benchmarks/fourrooms_block_ab.py \
        time --blocks /tmp/blocks.pkl --base)                                   # c20816d's kernel

A whole job's throughput swings 10-20 % from run to run on a shared 2-core machine, which hides a
5 % difference. This times the kernel alone: ``capture`` runs a real job
(``runs=100 episodes=20``, HSRS, slip on: 1000 envs) and keeps 30 of its blocks' inputs (the
Q tables, loop state and draws before the call); ``time`` calls the kernel on copies of them,
one block at a time, and prints the median. ``--base`` calls the positional kernel of c20816d
(``training/engines/sarsa_numba.py``, 44 arguments) with the same arrays. It found the cause of
the redesign's slowdown (a scalar twin that numba did not inline: 8.2 ms against 3.2 ms per block)
and shows the fix (``docs/benchmarks.md``).
"""
from __future__ import annotations

import argparse
import copy
import pickle
import sys
import tempfile
import time

import numpy as np


def capture(out: str, n_blocks: int = 30, skip: int = 5) -> None:
    import srs_torchrl.training.domains.fourrooms.engine as engine
    from srs_torchrl.train import main

    original, calls = engine.sarsa_numba.sarsa_block, []

    def keep(*args):
        if len(calls) < skip + n_blocks:
            calls.append(copy.deepcopy(args))
        return original(*args)

    engine.sarsa_numba.sarsa_block = keep
    sys.argv = ["train", "runs=100", "episodes=20", "progress=false", "logger=none", "hydra/job_logging=disabled",
                f"hydra.run.dir={tempfile.mkdtemp()}/job"]
    try:
        main()
    except SystemExit:
        pass
    as_dicts = [tuple(a._asdict() if hasattr(a, "_asdict") else a for a in c) for c in calls[skip:]]
    with open(out, "wb") as f:
        pickle.dump(as_dicts, f)
    print(f"kept {len(as_dicts)} blocks in {out}")


def base_arguments(c) -> tuple:
    """The same block as c20816d's positional ``sarsa_block`` takes it."""
    n_steps, budget, lp, rc, dr, env, sh, rates, log, _ = c
    return (n_steps, lp["table"], lp["idx"], lp["s"], lp["a"], rc["node"], rc["count"], rc["phi"], rc["steps"],
            rc["ep_ret"], rc["ep_env_ret"], rc["episodes_done"], budget, env["move"], env["goal"], env["start"],
            env["goal_reward"], env["slip"], dr["u_slip"], dr["shift"], dr["g_act"], env["max_steps"], sh["on"],
            sh["new_node"], sh["advanced"], sh["on_subgoal"], sh["potential"], sh["row_of"], sh["node0"],
            sh["count0"], sh["phi0"], sh["zero_terminal"], rates["gamma"], rates["lr"], rates["fused_update"],
            rates["temperature"], rates["expected"], log["steps"], log["terminated"], log["env_return"],
            log["shaped_return"], log["subgoals"], log["filled"], np.zeros(6))


def this_tree_arguments(c) -> tuple:
    from srs_torchrl.training.domains.fourrooms import kernel
    from srs_torchrl.training.engines.kernel_out import RunCounters
    from srs_torchrl.training.episode_log import EpisodeArrays

    kinds = [None, None, kernel.SarsaLoop, RunCounters, kernel.SarsaDraws, kernel.FourRoomsDynamics,
             kernel.LookupTables, kernel.SarsaRates, EpisodeArrays, None]
    return tuple(k(**a) if k else a for k, a in zip(kinds, c))


def time_blocks(path: str, base: bool, repeats: int) -> None:
    if base:
        from srs_torchrl.training.engines.sarsa_numba import sarsa_block
        make = base_arguments
    else:
        from srs_torchrl.training.domains.fourrooms.kernel import sarsa_block
        make = this_tree_arguments
    with open(path, "rb") as f:
        blocks = pickle.load(f)
    sarsa_block(*make(copy.deepcopy(blocks[0])))  # compiled (or loaded from the cache) outside the timing
    medians = []
    for _ in range(repeats):
        ts = []
        for c in blocks:
            args = make(copy.deepcopy(c))
            t0 = time.perf_counter()
            sarsa_block(*args)
            ts.append(time.perf_counter() - t0)
        medians.append(float(np.median(ts)) * 1e3)
    print(f"{'c20816d' if base else 'this tree'}: median ms per block over {len(blocks)} blocks, "
          f"{repeats} passes: {', '.join(f'{m:.3f}' for m in medians)}")


def main():
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("capture")
    c.add_argument("--out", required=True)
    t = sub.add_parser("time")
    t.add_argument("--blocks", required=True)
    t.add_argument("--base", action="store_true", help="call c20816d's positional kernel (run from that tree)")
    t.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    if args.cmd == "capture":
        capture(args.out)
    else:
        time_blocks(args.blocks, args.base, args.repeats)


if __name__ == "__main__":
    main()
