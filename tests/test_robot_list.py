"""available_robots() and --list: what loads, what the others need, which are arms (issue 22)."""

from __future__ import annotations

import pytest
from lxml import etree

import tdefx_pin as tp
from tdefx_pin import cli
from tdefx_pin.robot import joint_tree_kind, robot_kind, robot_statuses

from .catalogue.robot_trees import joint, robot


def test_available_robots_lists_only_names_that_load_as_given():
    names = tp.available_robots()
    status = {name: s for name, s, _, _ in robot_statuses()[0]}
    assert names and all(status[n] in ("runs", "unchecked") for n in names)
    assert not {"alex_psyonic_hands", "bravo7_gripper"} & set(names)
    assert {"baxter", "tiago_pro"} <= set(names)  # their mimic joints load (tdefx_pin.mimic)
    with pytest.raises(tp.RobotLoadError, match="mimics 'index_q1', which is not a joint"):
        tp.load_robot("alex_psyonic_hands")


def test_arms_only_are_one_serial_chain_and_the_record_says_so():
    arms = tp.available_robots(arms_only=True)
    assert {"two_link", "ur5", "panda", "kinova"} <= set(arms)
    assert not {"tiago", "allegro_left_hand", "alex_nub_hands"} & set(arms)
    assert set(arms) < set(tp.available_robots())
    for name in ("ur5", "tiago", "allegro_left_hand"):  # the record is what loading gives
        model = tp.load_robot(name).model
        assert robot_kind(name) == (joint_tree_kind(model), model.nv), name
    assert robot_kind("tiago")[0] == "tree" and robot_kind("ur5") == ("arm", 6)


def test_joint_tree_kind_tells_a_chain_from_a_branch(tmp_path):
    import pinocchio as pin

    chain = robot("a b", [joint("j1", "base", "a"), joint("j2", "a", "b")])
    fork = robot("a b", [joint("j1", "base", "a"), joint("j2", "base", "b")])
    kinds = []
    for content in (chain, fork):
        etree.fromstring(content)  # well-formed
        kinds.append(joint_tree_kind(pin.buildModelFromXML(content.decode())))
    assert kinds == ["arm", "tree"]


def test_list_shows_the_arms_plainly_then_what_the_others_are_or_need(capsys):
    assert cli.main(["--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    plain = [line for line in lines if " " not in line]
    assert plain == tp.available_robots(arms_only=True)
    tiago = next(line for line in lines if line.startswith("tiago_pro "))
    assert f"not one arm: its {robot_kind('tiago_pro')[1]} joints branch" in tiago
    hands = next(line for line in lines if line.startswith("alex_psyonic_hands "))
    assert "runs with --lock" in hands and "mimic" in hands and "a tree of" in hands
    listed = {line.split()[0] for line in lines}
    assert listed == {name for name, *_ in robot_statuses()[0]}  # every name, once
    assert len(lines) == len(listed)
