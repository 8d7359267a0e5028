"""The peer check of our DDPG + HER: Stable-Baselines3's DDPG with its ``HerReplayBuffer`` on a Fetch
task, on our epoch structure, writing test success per epoch beside our jobs' ``epochs.csv``.

    python benchmarks/sb3_her_fetch.py --out DIR [--env FetchPush-v4] [--seed 0] [--epochs 20] \\
        [--n-envs 16] [--batch-size 2048] [--cycles 50] [--batches 40] [--test-rollouts 10] [--no-normalize]

Matches our learning configuration (``env=fetchpush env.workers=16 agent.batch_size=2048``) where
SB3 can: ``n_envs`` envs (our workers) in a ``DummyVecEnv``; one "cycle" is one 50-step episode of
every env (``train_freq=(50, "step")``: SB3 counts steps of the vector env) followed by ``batches``
gradient steps of ``batch_size`` (``gradient_steps``): the same ratio of gradient steps to env steps;
``future`` relabelling with k = 4; 3 x 256 actor and critic; learning rates 1e-3; gamma 0.98; tau
0.05 (``--tau``); Gaussian action noise of 0.2; learning from the end of the first cycle (whose actions SB3
makes uniformly random: ``learning_starts``); and, unless
``--no-normalize``, running normalisation of the observation entries (``VecNormalize``: mean/std,
clipped to +-5, as Baselines' normaliser; the buffer keeps raw observations and SB3 normalises
sampled ones, so relabelled goals are normalised too). After every epoch of ``cycles`` cycles,
``test_rollouts`` greedy episodes of every env on a separate vector env with the same
normalisation statistics; success = the last step's ``is_success``, as our trainer scores it.

What stays different from Baselines (and from us): SB3's DDPG has no action L2 penalty, no clipping
of the TD target, no share of uniformly random actions (our ``random_eps`` 0.3), updates its
targets after every gradient step (ours: once per cycle, polyak 0.95; ``--tau 0.00128`` moves them as
far per cycle), and its policy sees the
achieved goal too (``MultiInputPolicy`` concatenates every entry; ours sees observation and goal).

Writes ``DIR/sb3_epochs.csv`` (epoch, train_env_steps, test_success_rate, wall_s) and
``DIR/sb3_config.json``. ``benchmarks/peer_curves.py`` draws it beside our jobs.
"""
from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import numpy as np


def make_venv(gym_id: str, n_envs: int, seed: int):
    import gymnasium as gym
    from stable_baselines3.common.env_util import make_vec_env

    import srs_torchrl.envs.fetch  # noqa: F401  (registers gymnasium-robotics, quietly)

    if gym_id not in gym.registry:
        raise SystemExit(f"--env {gym_id!r} is not a registered gymnasium env")
    return make_vec_env(gym_id, n_envs=n_envs, seed=seed, env_kwargs={"max_episode_steps": 50})


def test_success(model, venv, episodes_per_env: int) -> float:
    """Share of ``episodes_per_env`` greedy episodes of every env of ``venv`` whose last step succeeds
    (Fetch episodes are 50 steps in every env, so the vector env's autoreset keeps them aligned)."""
    successes = []
    for _ in range(episodes_per_env):
        obs = venv.reset()
        done = np.zeros(venv.num_envs, dtype=bool)
        while not done.all():
            action, _ = model.predict(obs, deterministic=True)
            obs, _, dones, infos = venv.step(action)
            for i in np.flatnonzero(dones & ~done):
                successes.append(float(infos[i]["is_success"]))
            done |= dones
    return float(np.mean(successes))


def main(argv=None):
    import torch
    from stable_baselines3 import DDPG, HerReplayBuffer
    from stable_baselines3.common.noise import NormalActionNoise
    from stable_baselines3.common.vec_env import VecNormalize

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--env", default="FetchPush-v4")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--epochs", type=int, default=20)
    p.add_argument("--n-envs", type=int, default=16)
    p.add_argument("--batch-size", type=int, default=2048)
    p.add_argument("--cycles", type=int, default=50)
    p.add_argument("--batches", type=int, default=40)
    p.add_argument("--test-rollouts", type=int, default=10)
    p.add_argument("--buffer-size", type=int, default=1_000_000)
    p.add_argument("--no-normalize", action="store_true")
    p.add_argument("--tau", type=float, default=0.05, help="SB3's soft target update, after every gradient step "
                   "(ours: 0.05 once per cycle; 1 - 0.95 ** (1 / batches) = 0.00128 moves the targets as far per cycle)")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "sb3_config.json").write_text(json.dumps({k: str(v) for k, v in vars(args).items()}, indent=1))

    venv = make_venv(args.env, args.n_envs, args.seed)
    test_venv = make_venv(args.env, args.n_envs, args.seed + 10_000)
    if not args.no_normalize:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=False, clip_obs=5.0, gamma=0.98)
        test_venv = VecNormalize(test_venv, norm_obs=True, norm_reward=False, clip_obs=5.0, training=False)
    action_dim = venv.action_space.shape[0]
    model = DDPG(
        "MultiInputPolicy", venv, learning_rate=1e-3, buffer_size=args.buffer_size,
        learning_starts=args.n_envs * 50 - 1, batch_size=args.batch_size, tau=args.tau, gamma=0.98,
        train_freq=(50, "step"), gradient_steps=args.batches,
        action_noise=NormalActionNoise(np.zeros(action_dim), 0.2 * np.ones(action_dim)),
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        policy_kwargs={"net_arch": [256, 256, 256]}, seed=args.seed, device="cpu", verbose=0)
    steps_per_epoch = args.cycles * 50 * args.n_envs
    path = args.out / "sb3_epochs.csv"
    t0 = time.perf_counter()
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["epoch", "train_env_steps", "test_success_rate", "wall_s"])
        for epoch in range(1, args.epochs + 1):
            model.learn(total_timesteps=steps_per_epoch, reset_num_timesteps=False, progress_bar=False)
            if not args.no_normalize:
                test_venv.obs_rms = venv.obs_rms  # the learner's statistics, frozen for the test
            rate = test_success(model, test_venv, args.test_rollouts)
            w.writerow([epoch, model.num_timesteps, f"{rate:.4f}", f"{time.perf_counter() - t0:.1f}"])
            f.flush()
            print(f"epoch {epoch}: {model.num_timesteps} env steps, test success {rate:.3f}", flush=True)
    return model


if __name__ == "__main__":
    main()
