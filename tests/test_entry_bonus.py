"""The NRS entry bonus (``shaping.variant=entry_bonus``): eta on every entry into a subgoal state,
nothing taken back, and only where an engine applies it as such."""
from __future__ import annotations

import pytest
import torch
from hydra import compose, initialize_config_dir
from torchrl.envs import TransformedEnv

from srs_torchrl.envs import FourRoomsEnv
from srs_torchrl.shaping import SubgoalSeries
from srs_torchrl.shaping.potentials import NaiveEntryBonus
from srs_torchrl.shaping.transform import SubgoalShaping
from srs_torchrl.train import CONF_DIR


def test_the_bonus_is_paid_on_each_entry_and_never_taken_back():
    torch.manual_seed(0)
    cells = [1, 2, 13, 14]  # states next to the start, so random walks enter and leave them often
    env = TransformedEnv(FourRoomsEnv(batch_size=[16]),
                         SubgoalShaping(SubgoalSeries.ordered([cells]), potential=NaiveEntryBonus(0.5), gamma=0.9))
    td = env.rollout(300, break_when_any_done=False)
    s, s_next = td["observation"], td["next", "observation"]  # [16, 300] states
    on, on_next = torch.isin(s, torch.tensor(cells)), torch.isin(s_next, torch.tensor(cells))
    bonus = (td["next", "reward"] - td["next", "env_reward"]).reshape(16, -1)
    expected = 0.5 * (on_next & ~on).reshape(16, -1).float()
    assert torch.equal(bonus, expected.to(bonus.dtype))
    assert (expected > 0).sum() > 20 and ((on & ~on_next).sum() > 20)  # entries and exits both happened


def _engine(tmp_path, *overrides):
    from srs_torchrl.training.builders import build_experiment
    from srs_torchrl.training.runner import make_engine

    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[f"output_dir={tmp_path}", "progress=false", "logger=none", "runs=1",
                                           "shaping=nrs", "shaping.variant=entry_bonus", *overrides])
    return make_engine(cfg, build_experiment(cfg))


def test_kernels_that_tabulate_potentials_refuse_it(tmp_path):
    assert _engine(tmp_path).kernel_name == "torch"  # kernel=auto: the torch kernel applies the bonus
    with pytest.raises(ValueError, match="tabulates potential-based shaping only"):
        _engine(tmp_path, "kernel=numba")
    assert type(_engine(tmp_path, "env=pinball", "episodes=1")).__name__ == "CollectorEngine"
