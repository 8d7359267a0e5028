"""Env steps per second of the Fetch trainer's env beside raw gymnasium-robotics stepping, and one
epoch's wall time beside its gradient steps.

    python benchmarks/pickplace_throughput.py [--env fetchpush] [--shaping none] [--workers 16] \\
        [--seconds 10] [--repeats 3] [--cycles 5] [overrides ...]

Extra arguments are Hydra overrides of the measured job (e.g. ``agent.batch_size=2048``; the
default job is ``env=pickplace shaping=hsrs``, 1 run, the authors' multi-goal task with HER).

Measures, in one process, ``--repeats`` rounds of (so that a change of load hits all alike):

* ``raw``: ``--workers`` copies of ``gymnasium.make(<the job's gym_id>)`` stepped one after another
  with random actions (resets included): the MuJoCo simulation's own speed;
* ``serial_env``: the trainer's env (its transforms: step counter, shaping, episode sums) over
  TorchRL's ``SerialEnv`` of ``GymEnv`` copies (``env.serial_env=true``), stepped by ``env.rollout``
  with random actions;
* ``batch_env``: the same over :class:`~srs_torchrl.envs.fetch_batch.FetchBatchEnv` (the default);

and then one epoch of ``--cycles`` cycles of ``OffPolicyTrainer`` (the job's loop) with its time
split into rollouts, gradient steps and test episodes: ``epoch_over_learn`` is the epoch's wall
time over its gradient steps' time.
"""
from __future__ import annotations

import argparse
import json
import statistics
import time

import torch
from hydra import compose, initialize_config_dir
from timing import run_header


def raw_gymnasium(gym_id: str, copies: int, seconds: float, seed: int = 0) -> float:
    import gymnasium as gym

    import srs_torchrl.envs.fetch  # noqa: F401  (registers gymnasium-robotics, quietly)

    envs = [gym.make(gym_id) for _ in range(copies)]
    for i, env in enumerate(envs):
        env.reset(seed=seed + i)
        env.action_space.seed(seed + i)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for env in envs:
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                env.reset()
        steps += copies
    rate = steps / (time.perf_counter() - t0)
    for env in envs:
        env.close()
    return rate


def compose_cfg(env: str, shaping: str, workers: int, cycles: int, extra=()):
    from srs_torchrl.config import register_configs
    from srs_torchrl.train import CONF_DIR

    register_configs()
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        return compose("config", overrides=[
            f"env={env}", f"shaping={shaping}", "runs=1", f"env.workers={workers}", "env.parallel=false",
            f"agent.cycles={cycles}", "agent.buffer_size=100000", "epochs=1", "output_dir=/tmp/bench", *extra])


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


def trainer_epoch(cfg) -> dict:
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
    return {"env_steps_per_s": round(s.env_steps / s.wall_s, 1), "env_steps": s.env_steps,
            "gradient_steps": s.gradient_steps, "wall_s": round(s.wall_s, 2), "rollout_s": round(s.rollout_s, 2),
            "learn_s": round(s.learn_s, 2), "test_s": round(s.test_s, 2),
            "ms_per_gradient_step": round(1000 * s.learn_s / max(s.gradient_steps, 1), 2),
            "rollout_steps_per_s": round(s.train_env_steps / max(s.rollout_s, 1e-9), 1),
            "epoch_over_learn": round(s.wall_s / max(s.learn_s, 1e-9), 3)}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--env", default="pickplace")
    p.add_argument("--shaping", default="hsrs")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--cycles", type=int, default=5)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--no-epoch", action="store_true", help="skip the trainer epoch")
    p.add_argument("overrides", nargs="*", help="Hydra overrides of the measured job")
    args = p.parse_intermixed_args()
    torch.set_num_threads(args.threads)
    out = {**run_header(), "env": args.env, "shaping": args.shaping, "workers": args.workers,
           "cycles": args.cycles, "overrides": args.overrides}
    cfgs = {name: compose_cfg(args.env, args.shaping, args.workers, args.cycles,
                              [*args.overrides, f"env.serial_env={name == 'serial_env'}"])
            for name in ("serial_env", "batch_env")}
    gym_id = cfgs["batch_env"].env.gym_id
    rounds = {"raw": [], "serial_env": [], "batch_env": []}
    for _ in range(args.repeats):
        rounds["raw"].append(raw_gymnasium(gym_id, args.workers, args.seconds))
        for name, cfg in cfgs.items():
            rounds[name].append(rollout_sps(cfg, args.seconds))
    out["env_steps_per_s"] = {k: [round(v, 1) for v in vs] for k, vs in rounds.items()}
    med = {k: statistics.median(vs) for k, vs in rounds.items()}
    out["median_ratio_to_raw"] = {k: round(med[k] / med["raw"], 3) for k in ("serial_env", "batch_env")}
    if not args.no_epoch:
        out["trainer_epoch"] = trainer_epoch(cfgs["batch_env"])
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
