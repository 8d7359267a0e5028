"""CollectorEngine: each run learns for exactly its episode budget, with the executed next action."""
from __future__ import annotations

import pytest
import torch
from hydra import compose, initialize_config_dir

from srs_torchrl.config import register_configs
from srs_torchrl.train import CONF_DIR
from srs_torchrl.training.builders import build_experiment
from srs_torchrl.training.engines import CollectorEngine

register_configs()


def experiment(*overrides):
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=["output_dir=/tmp/unused", "progress=false", *overrides])
    torch.manual_seed(cfg.seed)
    return cfg, build_experiment(cfg)


class SpyLoss(torch.nn.Module):
    """Wraps the loss and records, per run, how many transitions were learned from."""

    def __init__(self, loss, n):
        super().__init__()
        self.loss = loss
        self.learned = torch.zeros(n, dtype=torch.long)
        self.batches = []

    def forward(self, td):
        self.learned += td["learn_mask"].long().sum(-1)
        self.batches.append(td.clone())
        return self.loss(td)


@pytest.mark.parametrize("steps_per_batch", [1, 4])
def test_each_run_learns_exactly_its_budget(steps_per_batch):
    cfg, x = experiment("shaping=hsrs", "runs=1", "episodes=3", "env.max_steps=40",
                        f"steps_per_batch={steps_per_batch}")
    n = x.env.batch_size.numel()
    spy = SpyLoss(x.loss, n)
    x.loss = spy
    log = CollectorEngine(x, cfg.episodes, cfg.steps_per_batch).run()
    cols = log.columns()
    per_run_steps = torch.zeros(n, dtype=torch.long).index_add_(0, cols["run"], cols["steps"])
    assert torch.equal(torch.bincount(cols["run"], minlength=n), torch.full((n,), 3))
    # every step of every logged episode was learned from once, and nothing after the budget
    assert torch.equal(spy.learned, per_run_steps)


def test_next_action_is_the_executed_one():
    cfg, x = experiment("shaping=none", "runs=3", "episodes=2", "env.max_steps=1000")
    spy = SpyLoss(x.loss, 3)
    x.loss = spy
    CollectorEngine(x, cfg.episodes, 1).run()
    # consecutive batches: the a' of one transition is the action of the next (same episode)
    for prev, cur in zip(spy.batches, spy.batches[1:]):
        same_episode = ~prev["next", "terminated"].reshape(-1) & (prev["next", "observation"] == cur["observation"]).reshape(-1)
        assert torch.equal(prev["next", "action"].reshape(-1)[same_episode], cur["action"].reshape(-1)[same_episode])
