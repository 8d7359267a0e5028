"""Subgoal files: every bad file fails before training, naming the entry and the reason; good
files give the series and achiever the transform takes."""
from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

from srs_torchrl.shaping import CounterPotential
from srs_torchrl.shaping.achievers import FlagAchiever, RegionAchiever
from srs_torchrl.shaping.subgoal_file import SubgoalFileError, load_subgoal_file, parse_subgoal_doc

MOUNTAIN_CAR = spaces.Box(np.array([-1.2, -0.07], np.float32), np.array([0.6, 0.07], np.float32))


def write(tmp_path, text, name="subgoals.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def box(name="a", indices=(0,), low=(-1.0,), high=(-0.5,)):
    return {"name": name, "kind": "box", "indices": list(indices), "low": list(low), "high": list(high)}


def parse(subgoals, space=None, **top):
    return parse_subgoal_doc({"subgoals": subgoals, **top}, space, source="f.yaml")


# -- files that do not parse -----------------------------------------------------------------
def test_a_missing_file(tmp_path):
    with pytest.raises(SubgoalFileError, match="does not exist"):
        load_subgoal_file(tmp_path / "nope.yaml")


def test_yaml_that_does_not_parse(tmp_path):
    with pytest.raises(SubgoalFileError, match=r"subgoals.yaml: not valid YAML"):
        load_subgoal_file(write(tmp_path, "subgoals: [ {kind: box\n"))


def test_json_that_does_not_parse(tmp_path):
    with pytest.raises(SubgoalFileError, match=r"subgoals.json: not valid JSON"):
        load_subgoal_file(write(tmp_path, '{"subgoals": [', "subgoals.json"))


@pytest.mark.parametrize("doc, match", [
    ([1, 2], "expected a mapping"),
    ({"subgoals": []}, "non-empty list"),
    ({"series": [], }, "non-empty list"),
    ({"subgoals": [box()], "series": []}, "not both"),
    ({"subgoal": [box()]}, r"unknown top-level key\(s\) \['subgoal'\]"),
    ({"series": [{"label": "x", "subgoals": [box()]}]}, "label='x' must be an integer"),
    ({"series": [{"subgoals": [box()]}, {"label": 0, "subgoals": [box()]}]}, r"labels \[0, 0\] repeat"),
])
def test_a_bad_layout_says_what_is_expected(doc, match):
    with pytest.raises(SubgoalFileError, match=match):
        parse_subgoal_doc(doc)


# -- bad entries: each names the series, the subgoal and the reason ---------------------------
def test_an_unknown_kind_names_the_entry():
    with pytest.raises(SubgoalFileError, match=r"f.yaml: series 0, subgoal 2 'b': kind='boxx': expected one of "
                                               r"\['exact', 'box', 'radius', 'predicate'\]"):
        parse([box(), {"name": "b", "kind": "boxx"}])


@pytest.mark.parametrize("entry, match", [
    (box(low=(-1.0, 0.0)), "low has 2 values but indices has 1: wrong dims"),
    ({"kind": "radius", "indices": [0, 1], "centre": [0.0], "radius": 0.1}, "centre has 1 values but indices has 2"),
    ({"kind": "radius", "indices": [0], "centre": [0.0], "radius": -1}, "radius=-1: expected one finite number > 0"),
    ({"kind": "radius", "indices": [0], "centre": [0.0]}, "missing 'radius'"),
    ({"kind": "exact", "indices": [0], "value": "three"}, "expected a number or a list of numbers"),
    (box(low=(0.5,), high=(0.1,)), "an empty box"),
    (box(indices=(0, 0), low=(0, 0), high=(1, 1)), "listed twice"),
    ({**box(), "centre": [1]}, r"unknown key\(s\) \['centre'\] for kind 'box'"),
])
def test_a_wrong_entry_names_it_and_the_reason(entry, match):
    with pytest.raises(SubgoalFileError, match=r"series 0, subgoal 1 '\w+': .*" + match):
        parse([entry])


@pytest.mark.parametrize("entry, match", [
    (box(indices=(2,)), r"indices \[2\] are outside the observation's 2 dims: wrong dims"),
    (box(low=(-1.5,)), r"the box \[-1.5, -0.5\] on index 0 is outside the observation space's \[-1.2, 0.6\]"),
    (box(indices=(1,), low=(0.0,), high=(0.1,)), r"the box \[0, 0.1\] on index 1 is outside the observation space's \[-0.07, 0.07\]"),
    ({"kind": "radius", "indices": [0, 1], "centre": [0.0, 0.5], "radius": 0.1},
     r"0.5 on index 1 is outside the observation space's \[-0.07, 0.07\]"),
    ({"kind": "exact", "indices": [0], "value": 0.7}, r"0.7 on index 0 is outside"),
])
def test_an_entry_outside_the_observation_space(entry, match):
    with pytest.raises(SubgoalFileError, match=r"series 0, subgoal 1 '\w+': " + match):
        parse([entry], MOUNTAIN_CAR)


def test_exact_values_on_a_discrete_space():
    space = spaces.Discrete(16)
    parse([{"kind": "exact", "value": 15}], space)
    with pytest.raises(SubgoalFileError, match="16 on index 0 is outside the observation space's"):
        parse([{"kind": "exact", "value": 16}], space)
    with pytest.raises(SubgoalFileError, match="value 2.5 on index 0 is not an integer"):
        parse([{"kind": "exact", "value": 2.5}], space)


def test_the_observation_entry_of_a_dict_space():
    space = spaces.Dict({"observation": MOUNTAIN_CAR, "goal": spaces.Box(-1, 1, (3,))})
    sf = parse([box()], space, observation="observation")
    assert sf.in_key == "observation"
    with pytest.raises(SubgoalFileError, match=r"observation='obs' is not an entry of the observation space: "
                                               r"\['goal', 'observation'\]"):
        parse([box()], space, observation="obs")
    with pytest.raises(SubgoalFileError, match="name an entry with 'observation:', or use predicates"):
        parse([box()], space)
    with pytest.raises(SubgoalFileError, match="names an entry, but the observation space is a Box"):
        parse([box()], MOUNTAIN_CAR, observation="observation")


@pytest.mark.parametrize("spec, match", [
    ("has_key", r"expected 'module:function'"),
    ("no_such_module_xyz:f", r"cannot import module 'no_such_module_xyz' \(ModuleNotFoundError"),
    ("math:no_such_function", "module 'math' has no attribute 'no_such_function'"),
    ("math:pi", "'pi' is a float, not a callable"),
    ("operator:truth", r"cannot be called as truth\(env, obs, info\)"),
])
def test_a_predicate_that_cannot_be_used(spec, match):
    with pytest.raises(SubgoalFileError, match=r"series 0, subgoal 1 'p': predicate '.*': " + match):
        parse([{"name": "p", "kind": "predicate", "predicate": spec}])


def test_predicate_arguments_are_checked_against_its_signature():
    ok = {"name": "cell", "kind": "predicate", "predicate": "srs_torchrl.envs.minigrid_predicates:agent_at",
          "args": {"x": 1, "y": 2}}
    assert parse([ok]).predicates[0].args == {"x": 1, "y": 2}
    with pytest.raises(SubgoalFileError, match=r"cannot be called as agent_at\(env, obs, info, x=..., z=...\)"):
        parse([{**ok, "args": {"x": 1, "z": 2}}])
    with pytest.raises(SubgoalFileError, match="args=.*expected a mapping"):
        parse([{**ok, "args": [1, 2]}])


def test_predicates_and_regions_do_not_mix():
    pred = {"name": "p", "kind": "predicate", "predicate": "srs_torchrl.envs.minigrid_predicates:has_key"}
    with pytest.raises(SubgoalFileError, match="mixes predicates and observation regions"):
        parse([box(), pred])


def test_bad_edges_name_the_series():
    subgoals = [box("a"), box("b", low=(-0.4,), high=(0.0,))]
    with pytest.raises(SubgoalFileError, match=r"series 0: edge \['a', 'c'\]: 'c' is neither a subgoal name"):
        parse_subgoal_doc({"series": [{"order": "partial", "edges": [["a", "c"]], "subgoals": subgoals}]})
    with pytest.raises(SubgoalFileError, match=r"series 0: edges .* contain a cycle"):
        parse_subgoal_doc({"series": [{"order": "partial", "edges": [["a", "b"], ["b", "a"]], "subgoals": subgoals}]})
    with pytest.raises(SubgoalFileError, match="'edges' needs order: partial or branching"):
        parse_subgoal_doc({"series": [{"edges": [["a", "b"]], "subgoals": subgoals}]})
    with pytest.raises(SubgoalFileError, match="order='partial' needs 'edges'"):
        parse_subgoal_doc({"series": [{"order": "partial", "subgoals": subgoals}]})


# -- good files --------------------------------------------------------------------------------
def test_regions_of_every_kind_and_their_hits(tmp_path):
    doc = {"series": [
        {"label": 3, "subgoals": [
            {"name": "left", "kind": "box", "indices": [0], "low": [-1.2], "high": [-0.9]},
            {"name": "fast", "kind": "radius", "indices": [0, 1], "centre": [0.0, 0.05], "radius": 0.1},
            {"name": "top", "kind": "exact", "indices": [1], "value": [0.0]}]},
        {"label": 5, "subgoals": [box("only")]},
    ]}
    path = write(tmp_path, json.dumps(doc), "subgoals.json")
    sf = load_subgoal_file(path, MOUNTAIN_CAR)
    assert isinstance(sf.achiever, RegionAchiever) and sf.achiever.indices == [0, 1]
    assert sf.series.labels.tolist() == [3, 5] and sf.series.lengths.tolist() == [3, 1]
    assert sf.names == [["left", "fast", "top"], ["only"]]
    # an unconstrained dim's centre is the middle of the space (0 for both here), never compared
    assert sf.series.centres[0].flatten().tolist() == pytest.approx([-1.05, 0.0, 0.0, 0.05, -0.3, 0.0])
    obs = torch.tensor([[-1.0, 0.03], [0.05, 0.06], [0.2, 0.0], [-0.9, -0.07]])
    hits = sf.achiever.rows(torch.tensor([0]))(obs, sf.series.centres[:1]) & sf.series.valid[:1]
    assert hits.tolist() == [[True, False, False], [False, True, False], [False, False, True], [True, False, False]]


def test_repeat_gives_each_run_its_series_and_its_achiever_row():
    doc = {"series": [{"subgoals": [box("a")]},
                      {"label": 1, "subgoals": [{"kind": "radius", "indices": [0], "centre": [0.0], "radius": 0.1}]}]}
    sf = parse_subgoal_doc(doc).repeat(3)
    assert sf.series.labels.tolist() == [0, 0, 0, 1, 1, 1] and sf.achiever.kind[:, 0].tolist() == [1, 1, 1, 2, 2, 2]
    obs = torch.tensor([[-0.75]] * 3 + [[0.05]] * 3)
    assert sf.achiever(obs, sf.series.centres)[:, 0].tolist() == [True] * 6


def test_yaml_and_json_give_the_same_series(tmp_path):
    doc = {"subgoals": [box(), box("b", low=(-0.4,), high=(0.0,))]}
    import yaml

    a = load_subgoal_file(write(tmp_path, yaml.safe_dump(doc)), MOUNTAIN_CAR)
    b = load_subgoal_file(write(tmp_path, json.dumps(doc), "s.json"), MOUNTAIN_CAR)
    assert torch.equal(a.series.centres, b.series.centres) and torch.equal(a.series.successors, b.series.successors)


def test_a_partial_order_and_a_branching_series():
    subgoals = [box("a"), box("b", low=(-0.4,), high=(0.0,)), box("c", low=(0.1,), high=(0.5,))]
    p = parse_subgoal_doc({"series": [{"order": "partial", "edges": [["a", "c"], [1, 2]], "subgoals": subgoals}]})
    assert p.series.requires.tolist() == [[0, 0, 3]]
    b = parse_subgoal_doc({"series": [{"order": "branching", "edges": [["a", "c"], ["b", "c"]], "subgoals": subgoals}]})
    assert b.series.requires is None and b.series.successors[0].nonzero().tolist() == [[0, 1], [0, 2], [1, 3], [2, 3]]
    with pytest.raises(SubgoalFileError, match="mixes partial orders with total orders"):
        parse_subgoal_doc({"series": [{"order": "partial", "edges": [], "subgoals": subgoals},
                                      {"label": 1, "subgoals": subgoals}]})


def test_predicates_share_flags_across_series():
    at = "srs_torchrl.envs.minigrid_predicates:agent_at"
    doc = {"series": [
        {"subgoals": [{"name": "a", "kind": "predicate", "predicate": at, "args": {"x": 1, "y": 1}},
                      {"name": "b", "kind": "predicate", "predicate": at, "args": {"x": 2, "y": 1}}]},
        {"label": 1, "subgoals": [{"name": "b", "kind": "predicate", "predicate": at, "args": {"y": 1, "x": 2}}]},
    ]}
    sf = parse_subgoal_doc(doc)
    assert isinstance(sf.achiever, FlagAchiever) and sf.in_key == "subgoal_flags" and len(sf.predicates) == 2
    assert sf.series.centres[..., 0].tolist() == [[0.0, 1.0], [1.0, 0.0]]  # series 1 names flag 1 first
    assert sf.series.valid.tolist() == [[True, True], [True, False]]


def test_the_shipped_doorkey_file_loads_without_minigrid_imported():
    from importlib import resources

    sf = load_subgoal_file(resources.files("srs_torchrl") / "data" / "doorkey" / "human_subgoals.yaml")
    assert sf.names == [["key", "door", "goal"]] and [p.spec.split(":")[1] for p in sf.predicates] == \
        ["has_key", "door_open", "at_goal"]


def test_a_region_file_shapes_a_torchrl_gym_env():
    from torchrl.envs import GymWrapper, TransformedEnv, check_env_specs

    env = gym.make("MountainCar-v0")
    sf = parse([box("start", low=(-0.6,), high=(-0.4,)), box("top", low=(0.5,), high=(0.6,))], env.observation_space)
    tenv = TransformedEnv(GymWrapper(env), sf.transform(CounterPotential(1.0), gamma=0.99))
    check_env_specs(tenv)
    td = tenv.reset()
    assert td["subgoal_count"].item() == 1  # every MountainCar start lies in [-0.6, -0.4]
