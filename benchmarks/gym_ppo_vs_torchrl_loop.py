"""The generic PPO job's env steps per second beside TorchRL's own PPO example loop, same env and batch.

    python benchmarks/gym_ppo_vs_torchrl_loop.py [--env CartPole-v1] [--num-envs 8] [--frames 8192] [--repeats 3]
    python benchmarks/gym_ppo_vs_torchrl_loop.py --env MiniGrid-DoorKey-5x5-v0 --imports minigrid \\
        --wrappers minigrid.wrappers:ImgObsWrapper gymnasium.wrappers:FlattenObservation

Ours: ``run_job`` (the function ``python -m srs_torchrl.train`` calls) with ``env=gym agent=ppo``, one
run, shaping off, no logger; its rate is summary.json's ``steps_per_second`` (the training loop's
wall time: collection + GAE + the PPO epochs; not the start-up). TorchRL's: the loop of
``sota-implementations/ppo/ppo_mujoco.py`` (a ``Collector``, GAE under ``no_grad``, a
``ReplayBuffer`` over the batch with ``SamplerWithoutReplacement``, ``ClipPPOLoss``, Adam, gradient
clipping), written out here over the same env factory (``make_gym_env``: the same vector env of
``num-envs`` copies and transforms) and the same networks and hyperparameters. Both run the same
number of frames; the ratio ours / TorchRL's is the result (target >= 0.8).
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def ours(env_id: str, num_envs: int, fpb: int, extra: list[str]) -> tuple[float, int]:
    """Our job's steps/s and frames for ``ours.episodes`` episodes (the reference loop's count)."""
    import tempfile

    from hydra import compose, initialize_config_dir

    from srs_torchrl.config import register_configs
    from srs_torchrl.config_dir import CONF_DIR
    from srs_torchrl.training.runner import run_job

    register_configs()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[
            "env=gym", f"env.id={env_id}", "agent=ppo", "shaping=none", "logger=none", "progress=false", "runs=1",
            f"env.num_envs={num_envs}", f"agent.frames_per_batch={fpb}", f"episodes={ours.episodes}", *extra])
    from omegaconf import open_dict

    with open_dict(cfg):
        cfg.output_dir = tempfile.mkdtemp()  # (no Hydra run: the job directory by hand)
    s = run_job(cfg)
    return s["steps_per_second"], s["env_steps"]


def torchrl_loop(env_id: str, num_envs: int, frames: int, fpb: int, agent: dict, imports=(), wrappers=()
                 ) -> tuple[float, int]:
    from torchrl.collectors import Collector
    from torchrl.data import LazyTensorStorage, ReplayBuffer
    from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
    from torchrl.objectives import ClipPPOLoss
    from torchrl.objectives.value import GAE

    from srs_torchrl.training.domains.gym.env import make_gym_env
    from srs_torchrl.training.domains.gym.learners.nets import make_actor, make_state_value
    from srs_torchrl.training.domains.gym.spec import GymSpec

    env = make_gym_env(GymSpec(env_id, num_envs, 1, 1, agent["gamma"], {}, imports=tuple(imports),
                               wrappers=tuple(wrappers)), seed=0)
    actor, critic = make_actor(env, agent["hidden"]), make_state_value(env, agent["hidden"])
    fpb = math.ceil(fpb / num_envs) * num_envs
    collector = Collector(env, actor, frames_per_batch=fpb, total_frames=frames, auto_register_policy_transforms=False)
    buffer = ReplayBuffer(storage=LazyTensorStorage(fpb), sampler=SamplerWithoutReplacement(),
                          batch_size=agent["mini_batch_size"])
    adv = GAE(gamma=agent["gamma"], lmbda=agent["gae_lambda"], value_network=critic, average_gae=False)
    loss_module = ClipPPOLoss(actor, critic, clip_epsilon=agent["clip_epsilon"], entropy_bonus=False,
                              entropy_coeff=0.0, critic_coeff=agent["critic_coeff"], loss_critic_type="l2",
                              normalize_advantage=True)
    optim = torch.optim.Adam(loss_module.parameters(), lr=agent["lr"], eps=1e-5)
    n_mb = fpb // agent["mini_batch_size"]
    t0, done_frames, episodes = time.perf_counter(), 0, 0
    for data in collector:
        done_frames += data.numel()
        episodes += int(data["next", "done"].sum())
        with torch.no_grad():
            data = adv(data)
        buffer.extend(data.reshape(-1))
        for _ in range(agent["epochs"]):
            for _ in range(n_mb):
                batch = buffer.sample()
                out = loss_module(batch)
                loss = out["loss_objective"] + out["loss_critic"]
                optim.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(loss_module.parameters(), agent["max_grad_norm"])
                optim.step()
    wall = time.perf_counter() - t0
    collector.shutdown()
    return done_frames / wall, episodes


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--env", default="CartPole-v1")
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--frames", type=int, default=8192)
    p.add_argument("--frames-per-batch", type=int, default=1024)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--imports", nargs="*", default=[])
    p.add_argument("--wrappers", nargs="*", default=[])
    a = p.parse_args()
    torch.set_num_threads(1)
    agent = dict(gamma=0.99, lr=3e-4, hidden=[64, 64], mini_batch_size=64, epochs=10, gae_lambda=0.95,
                 clip_epsilon=0.2, critic_coeff=0.25, max_grad_norm=0.5)
    print(f"{a.env}, {a.num_envs} copies, {a.frames_per_batch} frames per batch, {a.frames} frames; "
          f"load {os.getloadavg()[0]:.2f}")
    ratios = []
    for i in range(a.repeats):
        ref, episodes = torchrl_loop(a.env, a.num_envs, a.frames, a.frames_per_batch, agent, a.imports, a.wrappers)
        ours.episodes = max(episodes, 1)
        extra = [f"env.imports=[{','.join(a.imports)}]", f"env.wrappers=[{','.join(a.wrappers)}]"]
        sps, steps = ours(a.env, a.num_envs, a.frames_per_batch, extra)
        ratios.append(sps / ref)
        print(f"repeat {i + 1}: torchrl loop {ref:.0f} steps/s ({a.frames} frames, {episodes} episodes); "
              f"ours {sps:.0f} steps/s ({steps} frames); ratio {sps / ref:.2f}; load {os.getloadavg()[0]:.2f}")
    print(f"median ratio ours / torchrl loop: {statistics.median(ratios):.2f}")


if __name__ == "__main__":
    main()
