"""What SubgoalShaping adds to the step time of a TorchRL Collector over 16 Gymnasium env copies.

    python benchmarks/gym_shaping_overhead.py [--num-envs 16] [--frames 32000] [--repeats 5] [--transform-alone]

For MountainCar-v0 and MiniGrid-DoorKey-5x5-v0 (flattened 7x7x3 view): the env of a Gymnasium job
(``make_gym_env``: 16 copies in one ``SyncVectorEnv`` in TorchRL's ``GymWrapper``, ``StepCounter``,
``RewardSum``) with and without ``SubgoalShaping`` (a 3-subgoal box series over observation
dims), a uniformly random policy, ``frames-per-batch`` frames per collector batch. The two variants
alternate within each repeat; the result is the median over repeats of (shaped - plain) / plain
per-frame time (target <= 10%).
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from srs_torchrl.shaping import BoxAchiever, SubgoalSeries, SubgoalShaping, make_potential  # noqa: E402
from srs_torchrl.training.domains.gym.env import make_gym_env  # noqa: E402
from srs_torchrl.training.domains.gym.spec import GymSpec  # noqa: E402

TASKS = {
    "MountainCar-v0": dict(spec={}, centres=[[-0.5], [-0.3], [0.2]], hw=[0.05], indices=[0]),
    # DoorKey's view: subgoals on three of its 147 codes (the cell in front of the agent: object, colour, state)
    "MiniGrid-DoorKey-5x5-v0": dict(spec=dict(imports=("minigrid",), wrappers=(
        "minigrid.wrappers:ImgObsWrapper", "gymnasium.wrappers:FlattenObservation")),
        centres=[[5, 4, 0], [4, 4, 2], [8, 1, 0]], hw=[0.5, 0.5, 0.5], indices=[78, 79, 80]),
}


def make(task: str, n: int, shaped: bool):
    t = TASKS[task]
    spec = GymSpec(task, n, 1, 1, 0.99, {}, **t["spec"])
    shaping = None
    if shaped:
        series = SubgoalSeries.ordered([t["centres"]]).repeat(n)
        shaping = SubgoalShaping(series, achiever=BoxAchiever(t["hw"], indices=t["indices"]),
                                 potential=make_potential("counter", 1.0), gamma=0.99)
    return make_gym_env(spec, seed=0, shaping=shaping)


def per_frame_us(task: str, n: int, frames: int, fpb: int, shaped: bool) -> float:
    from torchrl.collectors import Collector

    env = make(task, n, shaped)
    c = Collector(env, None, frames_per_batch=fpb, total_frames=frames + fpb)  # None: random actions
    it = iter(c)
    next(it)  # warm-up batch
    t0, got = time.perf_counter(), 0
    for data in it:
        got += data.numel()
        if got >= frames:
            break
    us = (time.perf_counter() - t0) / got * 1e6
    c.shutdown()
    return us


def transform_alone_us(task: str, n: int, calls: int = 2000) -> float:
    """``SubgoalShaping._step`` alone on one batched step of ``n`` envs (the input's clone subtracted)."""
    env = make(task, n, True)
    shaping = next(t for t in env.transform if isinstance(t, SubgoalShaping))
    td = env.rand_step(env.reset())
    root, nxt = td.exclude("next"), td["next"]
    for _ in range(100):
        shaping._step(root, nxt.clone(False))
    t0 = time.perf_counter()
    for _ in range(calls):
        shaping._step(root, nxt.clone(False))
    step = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(calls):
        nxt.clone(False)
    return (step - (time.perf_counter() - t0)) / calls * 1e6


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--frames", type=int, default=32000)
    p.add_argument("--frames-per-batch", type=int, default=1600)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--tasks", nargs="*", default=list(TASKS))
    p.add_argument("--transform-alone", action="store_true",
                   help="time SubgoalShaping._step alone on one batched step instead of the collector")
    a = p.parse_args()
    torch.set_num_threads(1)
    if a.transform_alone:
        for task in a.tasks:
            us = [transform_alone_us(task, a.num_envs) for _ in range(a.repeats)]
            print(f"{task}: SubgoalShaping._step alone, {a.num_envs} envs, load {os.getloadavg()[0]:.2f}: median "
                  f"{statistics.median(us):.1f} us per batched step (repeats {', '.join(f'{u:.1f}' for u in us)})")
        return
    for task in a.tasks:
        plain, shaped = [], []
        for _ in range(a.repeats):
            plain.append(per_frame_us(task, a.num_envs, a.frames, a.frames_per_batch, False))
            shaped.append(per_frame_us(task, a.num_envs, a.frames, a.frames_per_batch, True))
        ratios = [s / p_ - 1 for s, p_ in zip(shaped, plain)]
        print(f"{task}: {a.num_envs} copies, load {os.getloadavg()[0]:.2f}; per frame plain "
              f"{statistics.median(plain):.1f} us, shaped {statistics.median(shaped):.1f} us; overhead median "
              f"{100 * statistics.median(ratios):+.1f}% (repeats {', '.join(f'{100 * r:+.1f}%' for r in ratios)})")


if __name__ == "__main__":
    main()
