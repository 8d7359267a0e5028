"""Where the greedy DDPG policy takes the gripper on single-goal FetchReach, epoch by epoch.

    python benchmarks/fetchreach_drift.py [--epochs 8] [--random-eps 0.3] [--last-layer-scale 1] [--seed 0]

One run (the task of run 0 of a job seeded ``--seed``), 2 env workers, epochs of 10 cycles
(2,000 env steps), otherwise the trainer of ``python -m srs_torchrl.train env=fetchreach``.
Before training and after every epoch one greedy episode is rolled out and printed: the test and training success
rates, the gripper's distance to the goal at the end, its displacement from the start beside
the goal's, and the mean |action| of the position components. ``--random-eps 0.3`` is
Baselines' exploration, ``1.0`` uniformly random behaviour; ``--last-layer-scale 0.003``
shrinks the actor's last layer at initialisation (near-zero initial actions, as Lillicrap et
al. 2015 initialise it) to tell an initial drift from a learned one. Writes the rows as JSON
to ``--out`` too.
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from torchrl.envs.utils import ExplorationType, set_exploration_type


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--epochs", type=int, default=8)
    p.add_argument("--random-eps", type=float, default=0.3)
    p.add_argument("--last-layer-scale", type=float, default=1.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None)
    args = p.parse_args()
    torch.set_num_threads(1)

    import gymnasium as gym

    from srs_torchrl.config import register_configs
    from srs_torchrl.envs.fetch import SingleGoalFetch, fetch_task_seed
    from srs_torchrl.train import CONF_DIR
    from srs_torchrl.training.domains.fetch.build import build_fetch_experiment
    from srs_torchrl.training.offpolicy import OffPolicyTrainer

    register_configs()
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=["env=fetchreach", "shaping=none", "runs=1", f"seed={args.seed}",
                                           f"agent.random_eps={args.random_eps}", "agent.test_rollouts=2",
                                           "output_dir=/tmp/unused"])
    OmegaConf.resolve(cfg)
    torch.manual_seed(cfg.seed)
    goal = SingleGoalFetch(gym.make(cfg.env.gym_id), fetch_task_seed(cfg.seed, 0)).goal
    x = build_fetch_experiment(cfg)
    with torch.no_grad():  # the actor's last layer, in the trained and the target parameters
        for params in (x.loss.actor_network_params, x.loss.target_actor_network_params):
            last = max(int(k[-1]) for k in params.keys(True, True) if k[-2] == "weights")
            params.get(("module", "net", "weights", str(last))).mul_(args.last_layer_scale)
    ag = cfg.agent
    trainer = OffPolicyTrainer(x, 1, ag.cycles, ag.rollouts_per_cycle, ag.batches, ag.test_rollouts)
    rows = []
    for epoch in range(0, args.epochs + 1):
        t = time.perf_counter()
        if epoch == 0:  # the untrained policy
            row = {"test_success_rate": float("nan"), "success_rate": float("nan")}
        else:
            row = trainer.run().rows[-1]  # one more epoch (the trainer keeps its buffer and networks)
        with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
            td = x.env.rollout(cfg.env.max_steps, x.explore, auto_reset=True, break_when_any_done=False)
        start = td["observation"][0, 0, :3].numpy()
        end = td["next", "observation"][0, -1, :3].numpy()
        rows.append({
            "epoch": epoch, "test_success": row["test_success_rate"], "train_success": row["success_rate"],
            "goal_distance_start": float(np.linalg.norm(goal - start)),
            "goal_distance_end": float(np.linalg.norm(goal - end)),
            "displacement": [round(float(v), 3) for v in end - start],
            "goal_offset": [round(float(v), 3) for v in goal - start],
            "mean_abs_action": float(td["action"][0, :, :3].abs().mean()), "wall_s": time.perf_counter() - t,
        })
        r = rows[-1]
        print(f"epoch {epoch}: test success {r['test_success']:.2f}, train {r['train_success']:.2f}; end -> goal "
              f"{r['goal_distance_end']:.3f} (start {r['goal_distance_start']:.3f}); moved {r['displacement']} "
              f"(goal at {r['goal_offset']}); mean |a| {r['mean_abs_action']:.2f}; {r['wall_s']:.0f} s", flush=True)
    x.env.close()
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"args": vars(args), "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
