"""What SubgoalShaping adds to the step time of a TorchRL Collector over 16 Gymnasium env copies.

    python benchmarks/gym_shaping_overhead.py [--num-envs 16] [--frames 32000] [--repeats 5] [--tasks ...]
                                              [--carry] [--transform-alone] [--calls] [--layout vector|serial]

For MountainCar-v0 and MiniGrid-DoorKey-5x5-v0 (flattened 7x7x3 view), a uniformly random policy,
``frames-per-batch`` frames per collector batch, on one of two layouts of the 16 copies:

- ``--layout vector`` (default): the env of a Gymnasium job (``make_gym_env``: the copies in one
  ``SyncVectorEnv`` in TorchRL's ``GymWrapper``, ``StepCounter``, ``RewardSum``): one cheap batched
  step, where the transform's fixed cost per batched step weighs most;
- ``--layout serial``: TorchRL's ``SerialEnv`` of 16 ``GymWrapper`` copies (each a TorchRL env with
  its own step), the same transforms on top: the issue's wording, "a batch of 16 GymEnv copies".

In each layout, these variants:

- ``plain``: no shaping, ``RewardSum(["reward"])``;
- ``shaped``: with ``SubgoalShaping`` (a 3-subgoal box series over observation dims, the counter
  potential) as a Gymnasium job builds it (``state_entries="auto"``, here ``"count"``: it keeps
  ``subgoal_count`` alone) and the same ``RewardSum(["reward"])``: the transform's own cost (its step,
  ``subgoal_count`` and ``env_reward`` carried through the env and the collector), what issue 24 asks
  (target <= 10%);
- ``full``: the same with ``state_entries="full"`` (the transform's default: ``subgoal_node`` and
  ``subgoal_potential`` kept too, as for the naive or learned potential or a branching series);
- ``job``: the shaped env as a job builds it, ``RewardSum(["reward", "env_reward"])`` (the env
  return the job logs: a second sum, two more entries);
- ``carry`` (``--carry``): ``CarryOnly``, the shaped env's entries set to constants, no shaping
  computed (what carrying the entries costs, apart from the transform's own work).

The collectors of the variants are built once; each repeat steps ``frames`` frames of each,
one batch of each in turn (the order alternating), so that a loaded machine's drift hits them all
alike. Per repeat: the per-frame wall time (``perf_counter``) and the process's CPU time
(``process_time``: what the process itself spent, which a busy machine disturbs less) of each
variant; the result is the median over repeats of (variant - plain) / plain.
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
from srs_torchrl.training.domains.gym.env import job_transforms, make_gym_env, make_one  # noqa: E402
from srs_torchrl.training.domains.gym.spec import GymSpec  # noqa: E402

TASKS = {
    "MountainCar-v0": dict(spec={}, centres=[[-0.5], [-0.3], [0.2]], hw=[0.05], indices=[0]),
    # DoorKey's view: subgoals on three of its 147 codes (the cell in front of the agent: object, colour, state)
    "MiniGrid-DoorKey-5x5-v0": dict(spec=dict(imports=("minigrid",), wrappers=(
        "minigrid.wrappers:ImgObsWrapper", "gymnasium.wrappers:FlattenObservation")),
        centres=[[5, 4, 0], [4, 4, 2], [8, 1, 0]], hw=[0.5, 0.5, 0.5], indices=[78, 79, 80]),
}


VARIANTS = ("plain", "shaped", "full", "job")
LABELS = {"shaped": "shaped, same RewardSum(['reward']) (the transform's own cost)",
          "full": "shaped, state_entries='full' (node and potential kept too)",
          "job": "job env, RewardSum(['reward', 'env_reward']) (+ the env-return sum)",
          "carry": "carry, the transform's entries set to constants (what carrying them costs)"}


class CarryOnly(SubgoalShaping):
    """``SubgoalShaping`` with the same entries and specs but no computation: its step sets
    ``env_reward`` to the reward and the three state entries to constant tensors (``--carry``: how
    much of the overhead is the env, the collector and ``RewardSum`` carrying the entries)."""

    def _step(self, tensordict, next_tensordict):
        n = next_tensordict.batch_size.numel()
        zeros = self.__dict__.get("_zeros")
        if zeros is None or zeros[0].shape[0] != n:
            zeros = self.__dict__["_zeros"] = (torch.zeros(n, 1, dtype=torch.long), torch.zeros(n, 1))
        next_tensordict.set(self.env_reward_key, next_tensordict.get(self.reward_key))
        next_tensordict.set(self.count_key, zeros[0])
        next_tensordict.set(self.node_key, zeros[0])
        next_tensordict.set(self.potential_key, zeros[1])
        return next_tensordict


def make(task: str, n: int, variant: str, layout: str = "vector"):
    """The env of one of ``VARIANTS`` on ``layout`` (``vector`` or ``serial``)."""
    t = TASKS[task]
    spec = GymSpec(task, n, 1, 1, 0.99, {}, **t["spec"])
    shaping = None
    if variant != "plain":
        series = SubgoalSeries.ordered([t["centres"]]).repeat(n)
        cls = CarryOnly if variant == "carry" else SubgoalShaping
        shaping = cls(series, achiever=BoxAchiever(t["hw"], indices=t["indices"]),
                      potential=make_potential("counter", 1.0), gamma=0.99,
                      state_entries="full" if variant in ("full", "carry") else "auto")
    if layout == "vector":
        return make_gym_env(spec, seed=0, shaping=shaping, env_return=variant == "job")
    return make_serial(spec, shaping, env_return=variant == "job")


def make_serial(spec: GymSpec, shaping, env_return: bool):
    """``SerialEnv`` of ``spec.num_envs`` ``GymWrapper`` copies with a job's transforms
    (``job_transforms``: the same as ``make_gym_env``'s) on top of the batch."""
    from torchrl.envs import GymWrapper, SerialEnv, TransformedEnv

    def one():
        for module in spec.imports:
            __import__(module)
        return GymWrapper(make_one(spec), categorical_action_encoding=True)

    base = SerialEnv(spec.num_envs, one)
    base.set_seed(0)
    return TransformedEnv(base, job_transforms(base, spec, shaping, env_return=env_return))


def collector_times(task: str, n: int, frames: int, fpb: int, repeats: int, variants=VARIANTS,
                    layout: str = "vector"):
    """``{variant: [(wall us, cpu us) per frame, one per repeat]}``, the variants' batches interleaved."""
    from torchrl.collectors import Collector

    collectors, batches = {}, {}
    for v in variants:
        collectors[v] = Collector(make(task, n, v, layout), None, frames_per_batch=fpb, total_frames=-1)  # None: random
        batches[v] = iter(collectors[v])
        next(batches[v])  # warm-up batches (the first compiles numba's kernel, builds the tables)
        next(batches[v])
    out = {v: [] for v in variants}
    per_repeat = max(1, -(-frames // fpb))
    for r in range(repeats):
        wall, cpu, got = dict.fromkeys(variants, 0.0), dict.fromkeys(variants, 0.0), dict.fromkeys(variants, 0)
        for b in range(per_repeat):
            for v in (variants if (r * per_repeat + b) % 2 == 0 else variants[::-1]):
                t0, c0 = time.perf_counter(), time.process_time()
                data = next(batches[v])
                wall[v] += time.perf_counter() - t0
                cpu[v] += time.process_time() - c0
                got[v] += data.numel()
        for v in variants:
            out[v].append((wall[v] / got[v] * 1e6, cpu[v] / got[v] * 1e6))
    for c in collectors.values():
        c.shutdown()
    return out


def python_calls_per_step(task: str, n: int, variants, layout: str = "vector", batches: int = 5,
                          fpb: int = 1600) -> dict[str, float]:
    """Python function calls per batched env step of a Collector of each variant (``cProfile``'s count
    over ``batches`` batches of ``fpb`` frames after two warm-up batches): a count, so the same on a
    busy machine as on an idle one, what each carried entry costs in TorchRL's per-entry work."""
    import cProfile
    import pstats

    from torchrl.collectors import Collector

    out = {}
    for v in variants:
        collector = Collector(make(task, n, v, layout), None, frames_per_batch=fpb, total_frames=-1)
        batches_of = iter(collector)
        next(batches_of)
        next(batches_of)
        profile = cProfile.Profile()
        profile.enable()
        for _ in range(batches):
            next(batches_of)
        profile.disable()
        out[v] = pstats.Stats(profile).total_calls / (batches * fpb // n)
        collector.shutdown()
    return out


def transform_alone_us(task: str, n: int, calls: int = 2000) -> float:
    """``SubgoalShaping._step`` alone on one batched step of ``n`` envs (the input's clone subtracted; CPU time)."""
    env = make(task, n, "job")
    shaping = next(t for t in env.transform if isinstance(t, SubgoalShaping))
    td = env.rand_step(env.reset())
    root, nxt = td.exclude("next"), td["next"]
    for _ in range(100):
        shaping._step(root, nxt.clone(False))
    t0 = time.process_time()
    for _ in range(calls):
        shaping._step(root, nxt.clone(False))
    step = time.process_time() - t0
    t0 = time.process_time()
    for _ in range(calls):
        nxt.clone(False)
    return (step - (time.process_time() - t0)) / calls * 1e6


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--frames", type=int, default=32000)
    p.add_argument("--frames-per-batch", type=int, default=1600)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--tasks", nargs="*", default=list(TASKS))
    p.add_argument("--carry", action="store_true",
                   help="also a variant that carries the transform's entries without computing them")
    p.add_argument("--layout", choices=("vector", "serial"), default="vector",
                   help="the 16 copies in one gymnasium vector env (a job's env) or a SerialEnv of GymWrapper copies")
    p.add_argument("--calls", action="store_true",
                   help="count the Python calls per batched step of each variant (cProfile) instead of timing")
    p.add_argument("--transform-alone", action="store_true",
                   help="time SubgoalShaping._step alone on one batched step instead of the collector")
    a = p.parse_args()
    torch.set_num_threads(1)
    if a.transform_alone:
        for task in a.tasks:
            us = [transform_alone_us(task, a.num_envs) for _ in range(a.repeats)]
            print(f"{task}: SubgoalShaping._step alone (CPU time), {a.num_envs} envs, load {os.getloadavg()[0]:.2f}: median "
                  f"{statistics.median(us):.1f} us per batched step (repeats {', '.join(f'{u:.1f}' for u in us)})")
        return
    if a.calls:
        for task in a.tasks:
            calls = python_calls_per_step(task, a.num_envs, VARIANTS + (("carry",) if a.carry else ()), a.layout)
            print(f"{task}: Python calls per batched step of {a.num_envs} copies ({a.layout}): "
                  + ", ".join(f"{v} {c:.0f}" + ("" if v == "plain" else f" ({c - calls['plain']:+.0f})")
                              for v, c in calls.items()))
        return
    for task in a.tasks:
        variants = VARIANTS + (("carry",) if a.carry else ())
        res = collector_times(task, a.num_envs, a.frames, a.frames_per_batch, a.repeats, variants, a.layout)
        print(f"{task}: {a.num_envs} copies ({a.layout}), {a.repeats} repeats of {a.frames} frames per variant, load "
              f"{os.getloadavg()[0]:.2f}")
        for i, clock in enumerate(("wall", "cpu")):
            plain = [x[i] for x in res["plain"]]
            print(f"  {clock:4s} per frame: plain {statistics.median(plain):.1f} us")
            for v in variants[1:]:
                times = [x[i] for x in res[v]]
                ratios = [t / p_ - 1 for t, p_ in zip(times, plain)]
                print(f"  {clock:4s} {LABELS[v]}: {statistics.median(times):.1f} us per frame, overhead median "
                      f"{100 * statistics.median(ratios):+.1f}% (repeats {', '.join(f'{100 * q:+.1f}%' for q in ratios)})")


if __name__ == "__main__":
    main()
