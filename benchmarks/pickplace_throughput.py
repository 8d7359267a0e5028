"""Env steps per second: the pick-and-place trainer beside the raw gymnasium env.

    python benchmarks/pickplace_throughput.py [--seconds 20] [--workers 2] [--cycles 5] [overrides ...]

Extra arguments are Hydra overrides of the measured job (the default is ``env=pickplace``: the
authors' multi-goal task with HER; e.g. ``agent.batch_size=256`` for Baselines' per-worker batch,
``env.goal=single agent.her=none`` for the single-goal task without HER).

Measures, one after the other in one process:

* ``raw_gymnasium``: ``gymnasium.make("FetchPickAndPlace-v4")`` stepped with random actions
  in this process (resets included): the MuJoCo simulation's own speed.
* ``torchrl_serial_rollout`` / ``torchrl_parallel_rollout``: the trainer's batched env (1 run x
  ``--workers`` workers, SerialEnv / ParallelEnv, with the subgoal shaping transform) stepped
  by ``env.rollout`` with random actions.
* ``trainer_serial`` / ``trainer_parallel``: ``OffPolicyTrainer`` (the loop of
  ``python -m srs_torchrl.train env=pickplace shaping=hsrs``) for one epoch of ``--cycles``
  cycles with the Baselines defaults per cycle (2 rollouts per worker, 40 batches of 256,
  3 x 256 networks) and 10 test rollouts: all env steps (test included) over the wall time,
  and the split of that time between rollouts, learning and tests.
"""
from __future__ import annotations

import argparse
import json
import time

import torch
from hydra import compose, initialize_config_dir
from timing import run_header


def raw_gymnasium(seconds: float, seed: int = 0) -> float:
    import gymnasium as gym

    import srs_torchrl.envs.fetch  # noqa: F401  (registers gymnasium-robotics, quietly)

    env = gym.make("FetchPickAndPlace-v4")
    env.reset(seed=seed)
    env.action_space.seed(seed)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - t0)


def compose_cfg(workers: int, parallel: bool, cycles: int, extra=()):
    from srs_torchrl.config import register_configs
    from srs_torchrl.train import CONF_DIR

    register_configs()
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        return compose("config", overrides=[
            "env=pickplace", "shaping=hsrs", "runs=1", f"env.workers={workers}", f"env.parallel={parallel}",
            "env.mp_start_method=fork", f"agent.cycles={cycles}", "agent.buffer_size=100000", "epochs=1",
            "output_dir=/tmp/bench", *extra])


def rollout_sps(cfg, seconds: float) -> float:
    from srs_torchrl.training.domains.fetch.build import build_fetch_experiment

    x = build_fetch_experiment(cfg)
    try:
        x.env.rollout(50, break_when_any_done=False)  # warm-up
        steps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            x.env.rollout(50, break_when_any_done=False)
            steps += 50 * x.env.batch_size.numel()
        return steps / (time.perf_counter() - t0)
    finally:
        x.env.close()


def trainer_sps(cfg) -> dict:
    from srs_torchrl.training.domains.fetch.build import build_fetch_experiment
    from srs_torchrl.training.offpolicy import OffPolicyTrainer

    x = build_fetch_experiment(cfg)
    ag = cfg.agent
    try:
        tr = OffPolicyTrainer(x, 1, ag.cycles, ag.rollouts_per_cycle, ag.batches, ag.test_rollouts)
        tr.run()
    finally:
        x.env.close()
    s = tr.stats
    return {"env_steps_per_s": s.env_steps / s.wall_s, "env_steps": s.env_steps, "gradient_steps": s.gradient_steps,
            "wall_s": round(s.wall_s, 2), "rollout_s": round(s.rollout_s, 2), "learn_s": round(s.learn_s, 2),
            "test_s": round(s.test_s, 2), "rollout_steps_per_s": s.train_env_steps / max(s.rollout_s, 1e-9)}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--cycles", type=int, default=5)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--serial-only", action="store_true", help="skip the ParallelEnv measurements")
    p.add_argument("overrides", nargs="*", help="Hydra overrides of the measured job")
    args = p.parse_intermixed_args()
    torch.set_num_threads(args.threads)
    out = {**run_header(), "workers": args.workers, "cycles": args.cycles, "overrides": args.overrides}
    out["raw_gymnasium"] = raw_gymnasium(args.seconds)
    for parallel in (False,) if args.serial_only else (False, True):
        name = "parallel" if parallel else "serial"
        cfg = compose_cfg(args.workers, parallel, args.cycles, args.overrides)
        out[f"torchrl_{name}_rollout"] = rollout_sps(cfg, args.seconds)
        out[f"trainer_{name}"] = trainer_sps(cfg)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
