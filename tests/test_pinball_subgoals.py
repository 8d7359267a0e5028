"""One test of where a pinball subgoal may lie, shared by the trainer (centres) and the collection app
(whole circles): srs_torchrl/envs/pinball_subgoals.py (issue 26)."""
from __future__ import annotations

import logging

import pytest
import torch

from srs_torchrl.envs.pinball_map import STANDARD_MAPS, PinballMap
from srs_torchrl.envs.pinball_subgoals import FIT_REASONS, subgoal_fit, subgoals_free


@pytest.mark.parametrize("name", STANDARD_MAPS)
def test_centres_are_is_free_and_circles_are_is_free_with_the_radius_as_margin(name):
    pmap = PinballMap.standard(name)
    xy = torch.rand(4000, 2, dtype=torch.float64, generator=torch.Generator().manual_seed(0)) * 1.2 - 0.1
    for radius in (0.0, 0.02, 0.04, 0.1):
        assert torch.equal(subgoals_free(pmap, xy, radius), pmap.is_free(xy, margin=radius)), radius


def test_the_reasons():
    pmap = PinballMap.standard("simple")
    xy = torch.tensor([[0.3, 0.75], [1.2, 0.5], [0.55, 0.85], [0.3, 0.03], [0.75, 0.305]], dtype=torch.float64)
    assert [FIT_REASONS[i] for i in subgoal_fit(pmap, xy, 0.04).tolist()] == [
        "free", "outside", "inside", "leaves", "overlaps"]
    with pytest.raises(ValueError, match="radius=-1: expected a circle radius >= 0"):
        subgoal_fit(pmap, xy, -1)


def test_the_trainer_and_the_app_use_this_test():
    from srs_torchrl.collect import tasks
    from srs_torchrl.training import builders

    assert builders.subgoals_free is subgoals_free  # the trainer's check_pinball_subgoals
    task = tasks.make_task("pinball")
    assert "overlaps an obstacle" in task._refusal(1, 0.75, 0.305)  # centre free, circle over an obstacle


def test_the_trainer_still_accepts_the_papers_random_series_with_a_warning(caplog):
    from srs_torchrl.shaping.sources import paper_subgoal_file, read_subgoal_csv
    from srs_torchrl.training.builders import check_pinball_subgoals

    pmap = PinballMap.standard("simple")
    series, _ = read_subgoal_csv(paper_subgoal_file("pinball", "random"), ["x", "y"], ("radius",))
    with caplog.at_level(logging.WARNING):
        check_pinball_subgoals(series, pmap, "shaping.subgoals=random", strict=False)
    assert "subgoal 1 of series 2" in caplog.text and "subgoal 1 of series 6" in caplog.text
    assert "subgoal 2 of series 8" in caplog.text and "kept" in caplog.text
    with pytest.raises(ValueError, match="inside an obstacle or outside the walls"):
        check_pinball_subgoals(series, pmap, "x.csv", strict=True)
    human, _ = read_subgoal_csv(paper_subgoal_file("pinball", "human"), ["x", "y"], ("radius",))
    check_pinball_subgoals(human, pmap, "shaping.subgoals=human")  # centres all free: no error
