"""One hindsight sample of 1536 transitions from a 1 M-transition buffer: the index sampler beside
torchrl's ``HERReplayBuffer`` (the trainer's ``agent.her_sampler=index`` and ``torchrl``).

    python benchmarks/her_sample.py [--transitions 1000000] [--runs 1] [--batch 1536] [--repeats 30] [--out FILE]

Both buffers hold the same transitions: Fetch-sized entries of every key a shaped HER job stores
(``replay.STORED_KEYS`` + ``replay.GOAL_KEYS``: observation 25 and next observation 25, action 4,
desired and next achieved goal 3, rewards, flags, subgoal state), 50-step episodes, ``--transitions``
per run for ``--runs`` runs (default: one run, the authors' per-run buffer). Measured, one thread
(the trainer's default):

* ``sample_ms``: ``buffer.sample()`` (a ``[runs, 1536]`` batch, 80% relabelled, the env reward
  recomputed by ``FetchRewardFn``), median / min / max over ``--repeats`` calls, after a warm-up;
* ``first_after_extend_ms``: the first sample after storing one cycle's episodes (2 x 50 steps),
  as a training cycle has it (``HERReplayBuffer`` then rebuilds its cache of episode ends);
* ``sample_batch_ms``: the trainer's whole ``replay.sample_batch`` (the buffer's sample, the
  shaped reward rebuilt, the normalised network inputs) with the index sampler.
"""
from __future__ import annotations

import argparse
import json
import statistics
import time
from types import SimpleNamespace

import torch
from tensordict import TensorDict
from timing import run_header

from srs_torchrl.agents.ddpg import ObservationNormalizer
from srs_torchrl.envs.fetch import FetchRewardFn
from srs_torchrl.training.her_sampler import HindsightReplayBuffer
from srs_torchrl.training.hindsight import HindsightReplay
from srs_torchrl.training.replay import sample_batch

T = 50


def transitions(n: int, runs: int = 1, seed: int = 0) -> TensorDict:
    """``[n, runs]`` stored transitions of ``n // T`` whole episodes, random values of Fetch's sizes."""
    g = torch.Generator().manual_seed(seed)
    f = lambda *d: torch.rand(n, runs, *d, generator=g)  # noqa: E731
    i = lambda *d: torch.randint(0, 3, (n, runs, *d), generator=g)  # noqa: E731
    done = (torch.arange(n) % T == T - 1).reshape(n, 1, 1).expand(n, runs, 1).clone()
    step = (torch.arange(n) % T + 1).reshape(n, 1, 1).expand(n, runs, 1).clone()
    env_reward = -(f(1) > 0.1).float()
    return TensorDict({
        "observation": f(25), "action": f(4) * 2 - 1, "subgoal_count": i(1), "subgoal_node": i(1),
        "subgoal_potential": f(1), "desired_goal": f(3),
        "next": {"observation": f(25), "reward": env_reward + 0.1, "env_reward": env_reward, "done": done,
                 "terminated": torch.zeros_like(done), "truncated": done.clone(), "is_success": f(1) > 0.9,
                 "subgoal_count": i(1), "subgoal_node": i(1), "subgoal_potential": f(1), "step_count": step,
                 "achieved_goal": f(3), "shaping": torch.full((n, runs, 1), 0.1)},
    }, [n, runs])


def fill(buffer, data: TensorDict, chunk: int = 50_000) -> None:
    for s in range(0, data.shape[0], chunk):
        buffer.extend(data[s:s + chunk])


def timed(fn, repeats: int) -> dict:
    fn()  # warm-up (and HERReplayBuffer's episode cache)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t) * 1e3)
    return {"median": round(statistics.median(times), 2), "min": round(min(times), 2), "max": round(max(times), 2)}


def first_after_extend(buffer, cycle: TensorDict, repeats: int) -> dict:
    times = []
    for _ in range(repeats):
        buffer.extend(cycle)
        t = time.perf_counter()
        buffer.sample()
        times.append((time.perf_counter() - t) * 1e3)
    return {"median": round(statistics.median(times), 2), "min": round(min(times), 2), "max": round(max(times), 2)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--transitions", type=int, default=1_000_000)
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--batch", type=int, default=1536)
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    out = run_header() | {"transitions_per_run": a.transitions, "runs": a.runs, "batch": a.batch,
                          "repeats": a.repeats}
    data = transitions(a.transitions, a.runs)
    cycle = transitions(2 * T, a.runs, seed=1)
    reward_fn = FetchRewardFn("FetchPickAndPlace-v4")
    out["bytes_per_transition"] = sum(v[0, 0].numel() * v.element_size() for v in data.values(True, True))

    new = HindsightReplayBuffer(reward_fn, a.runs, a.transitions, a.batch, "future", 4, T)
    fill(new, data)
    out["index"] = {"sample_ms": timed(new.sample, a.repeats),
                    "first_after_extend_ms": first_after_extend(new, cycle, min(a.repeats, 10))}
    x = SimpleNamespace(buffer=new, shaping=None, obs_keys=("observation", "desired_goal"),
                        normalizer=ObservationNormalizer(a.runs, 28))
    out["index"]["sample_batch_ms"] = timed(lambda: sample_batch(x, False), a.repeats)
    del new, x

    old = HindsightReplay(a.runs, a.transitions, a.batch, "future", 4, reward_fn, episode_steps=T)
    fill(old, data)
    out["torchrl"] = {"sample_ms": timed(old.sample, a.repeats),
                      "first_after_extend_ms": first_after_extend(old, cycle, min(a.repeats, 10))}
    out["speedup_median"] = round(out["torchrl"]["sample_ms"]["median"] / out["index"]["sample_ms"]["median"], 1)
    text = json.dumps(out, indent=1)
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
