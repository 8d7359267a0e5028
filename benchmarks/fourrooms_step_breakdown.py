"""Per-call cost of the pieces of one batched four-rooms step, each timed in isolation.

    python benchmarks/fourrooms_step_breakdown.py [--envs 1000] [--calls 300]

Prints milliseconds per call of the base env step, the env with StepCounter, + SubgoalShaping,
+ RewardSum, and of the Boltzmann actor (the ProbabilisticActor with GumbelCategorical) beside a
plain ``torch.distributions.Categorical`` sample.
"""
from __future__ import annotations

import argparse
import json
import time

import torch
from tensordict import TensorDict
from torchrl.envs import Compose, RewardSum, StepCounter, TransformedEnv

from srs_torchrl.agents import QTable, boltzmann_actor
from srs_torchrl.envs import FourRoomsEnv
from srs_torchrl.shaping import CounterPotential, SubgoalSeries, SubgoalShaping


def per_call_ms(fn, calls: int) -> float:
    for _ in range(10):
        fn()
    t = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - t) / calls * 1e3


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--envs", type=int, default=1000)
    p.add_argument("--calls", type=int, default=300)
    args = p.parse_args()
    torch.set_num_threads(1)
    n = args.envs
    series = SubgoalSeries.ordered([[25, 62]])
    variants = {
        "base env": lambda: None,
        "+ StepCounter": lambda: Compose(StepCounter(1000)),
        "+ SubgoalShaping": lambda: Compose(StepCounter(1000), SubgoalShaping(series, potential=CounterPotential(0.01))),
        "+ RewardSum": lambda: Compose(StepCounter(1000), SubgoalShaping(series, potential=CounterPotential(0.01)),
                                       RewardSum(in_keys=["reward", "env_reward"])),
    }
    out = {"envs": n, "date": time.strftime("%Y-%m-%d %H:%M")}
    for name, make in variants.items():
        transform = make()
        env = FourRoomsEnv(batch_size=[n]) if transform is None else TransformedEnv(FourRoomsEnv(batch_size=[n]), transform)
        state = {"td": env.reset()}
        state["td"]["action"] = env.action_spec.rand()

        def step():
            td, nxt = env.step_and_maybe_reset(state["td"])
            nxt["action"] = td["action"]
            state["td"] = nxt

        out[f"env step, {name}"] = per_call_ms(step, args.calls)
    q = QTable(n, 104, 4)
    actor = boltzmann_actor(q, 0.01)
    td = TensorDict({"observation": torch.zeros(n, dtype=torch.long)}, [n])
    with torch.no_grad():
        out["Boltzmann actor (GumbelCategorical)"] = per_call_ms(lambda: actor(td), args.calls)
        out["torch Categorical sample"] = per_call_ms(
            lambda: torch.distributions.Categorical(logits=q(td["observation"]) / 0.01).sample(), args.calls)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
