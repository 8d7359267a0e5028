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
time over its gradient steps' time. ``--epoch-rollouts sync async`` measures one epoch of each
``agent.rollouts`` mode, one after the other (``--repeats 0`` skips the env rounds); an ``async``
epoch's rollouts run in a child process beside the gradient steps (``actor_s``: their collection
there; ``rollout_s``: the learner's wait for them and their storing; ``actor_start_s``: the wait
for the child to be built, once per job, left out of the ratios), and ``epoch_over_sync_learn``
is its wall time over the ``sync`` epoch's gradient steps, which ran with nothing beside them.

    python benchmarks/pickplace_throughput.py --env pickplace --shaping hsrs --workers 16 --cycles 50 \
        --repeats 0 agent.batch_size=2048 --epoch-rollouts sync async     # (the overrides before it)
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
            "learn_s": round(s.learn_s, 2), "test_s": round(s.test_s, 2), "actor_s": round(s.actor_s, 2),
            "actor_start_s": round(s.actor_start_s, 2),
            "ms_per_gradient_step": round(1000 * s.learn_s / max(s.gradient_steps, 1), 2),
            "rollout_steps_per_s": round(s.train_env_steps / max(s.rollout_s, 1e-9), 1),
            # the epoch without the rollout process's start (once per job: not part of an epoch)
            "epoch_over_learn": round((s.wall_s - s.actor_start_s) / max(s.learn_s, 1e-9), 3)}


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
    p.add_argument("--epoch-rollouts", nargs="+", default=["sync"], choices=["sync", "lagged", "async"],
                   help="agent.rollouts of the measured epochs, one epoch each")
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
    if args.repeats > 0:
        out["env_steps_per_s"] = {k: [round(v, 1) for v in vs] for k, vs in rounds.items()}
        med = {k: statistics.median(vs) for k, vs in rounds.items()}
        out["median_ratio_to_raw"] = {k: round(med[k] / med["raw"], 3) for k in ("serial_env", "batch_env")}
    if not args.no_epoch:
        epochs = {}
        for mode in args.epoch_rollouts:
            cfg = compose_cfg(args.env, args.shaping, args.workers, args.cycles,
                              [*args.overrides, "env.serial_env=false", f"agent.rollouts={mode}"])
            epochs[mode] = trainer_epoch(cfg)
            print(f"{mode}: {json.dumps(epochs[mode])}", flush=True)
        if "sync" in epochs:
            for mode, e in epochs.items():
                e["epoch_over_sync_learn"] = round((e["wall_s"] - e["actor_start_s"]) / max(epochs["sync"]["learn_s"],
                                                                                            1e-9), 3)
        out["trainer_epoch"] = epochs["sync"] if list(epochs) == ["sync"] else epochs
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
