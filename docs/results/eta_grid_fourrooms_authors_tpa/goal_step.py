"""The goal step under the two terminal potentials, shown in the Q table of a small run.

    python docs/results/eta_grid_fourrooms_authors_tpa/goal_step.py [--runs 10] [--episodes 100]

For HSRS at eta 0.1 and 1 (the authors' code values otherwise: lr 0.25, temperature 0.01, no
slip), with the terminal potential zeroed (ours) and never zeroed (the authors'), it trains
`--runs` runs per human series for `--episodes` episodes and prints, over all runs: the shaped
reward of the step into the goal after both subgoals (K = 2: 1 + gamma * Phi(goal) - eta * K),
and in the learned Q table, at the two cells next to the goal, Q of the move into the goal minus
the best other move (positive: the learner prefers the goal), with the share of runs where it is
positive. Prints one JSON line per setting.
"""
from __future__ import annotations

import argparse
import json

import torch
from hydra import compose, initialize_config_dir

from srs_torchrl.config import register_configs
from srs_torchrl.config_dir import CONF_DIR
from srs_torchrl.training.builders import build_experiment
from srs_torchrl.training.runner import make_engine


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=10)
    p.add_argument("--episodes", type=int, default=100)
    args = p.parse_args()
    register_configs()
    for eta in (0.1, 1.0):
        for terminal in ("zero", "authors"):
            with initialize_config_dir(CONF_DIR, version_base="1.3"):
                cfg = compose("config", overrides=[
                    "output_dir=/tmp/unused", "logger=none", "progress=false", f"runs={args.runs}",
                    f"episodes={args.episodes}", f"shaping.eta={eta}", f"shaping.terminal_potential={terminal}"])
            torch.manual_seed(cfg.seed)
            x = build_experiment(cfg)
            engine = make_engine(cfg, x)
            engine.run()
            base = x.env.base_env
            q = x.loss.qtable.table.detach()  # [R, S, A]
            gaps = []
            for s in range(base.table.shape[0]):
                into = (base.table[s] == base.goal).nonzero().flatten()
                if s == base.goal or into.numel() != 1:
                    continue
                a = int(into[0])
                others = torch.cat([q[:, s, :a], q[:, s, a + 1:]], 1).max(1).values
                gaps.append(q[:, s, a] - others)
            gap = torch.stack(gaps, 1)  # [R, cells next to the goal]
            gamma = float(cfg.agent.gamma)
            phi_goal = 0.0 if terminal == "zero" else eta * 2
            steps = engine.episode_log.data["steps"].double()
            print(json.dumps({
                "eta": eta, "terminal_potential": terminal,
                "goal_step_shaped_reward_after_2_subgoals": round(1.0 + gamma * phi_goal - eta * 2, 4),
                "q_goal_move_minus_best_other_mean": round(float(gap.mean()), 4),
                "share_of_runs_preferring_the_goal_at_both_cells": round(float((gap > 0).all(1).double().mean()), 3),
                f"mean_steps_of_episodes_{args.episodes - 9}_{args.episodes}": round(float(steps[:, -10:].mean()), 1),
            }), flush=True)


if __name__ == "__main__":
    main()
