"""A planner as one robot of a team: teammates' plans and samples, bad messages, dropouts."""

import numpy as np
import pytest

from pmcts import Planner

MISSION = {"search": {"iterations": 60}}
POSE = (5000.0, 5000.0, 0.3)


def robot(identity, seed=4, **settings):
    planner = Planner(mission=MISSION, seed=seed)
    planner.join_team(identity, **settings)
    return planner


def test_a_teammates_plan_moves_a_robot_off_the_same_place():
    a, b = robot(0), robot(1)
    first = a.plan(POSE)
    alone = b.plan(POSE)
    # The same seed at the same pose makes the same choice alone.
    assert first.primitive == alone.primitive
    c = robot(1)
    message = a.announce(first)
    assert (message["robot"], message["decision"]) == (0, 0)
    assert message["points"].shape == (len(first.waypoints), 2)
    assert c.teammate_plan(message["robot"], message["decision"], message["points"])
    assert len(c.teammate_plans) == 1
    told = c.plan(POSE)
    assert told.primitive != first.primitive
    # The teammate's samples of that decision take the plan's place.
    points = first.waypoints[:, :2]
    c.observe_teammate(0, 0, points, np.full(len(points), 0.1))
    assert c.teammate_plans == []
    assert (c.n_own_samples, c.n_samples) == (0, len(points))
    assert not c.teammate_plan(0, 0, message["points"])


def test_a_plan_lapses_when_its_teammate_goes_silent():
    a, b = robot(0, seed=5), robot(1, seed=6, plan_lifetime=2)
    plan = a.plan((3000.0, 3000.0, 0.0))
    message = a.announce(plan)
    b.teammate_plan(message["robot"], message["decision"], message["points"])
    pose = (7000.0, 7000.0, 3.0)
    for expected in [1, 1, 0]:
        assert len(b.teammate_plans) == expected
        step = b.plan(pose)
        points = step.waypoints[:, :2]
        b.observe(points, np.zeros(len(points)))
        pose = step.path_end
    assert b.n_own_samples == b.n_samples


def test_bad_messages_are_refused_and_change_nothing():
    a, b = robot(0, seed=8), robot(1, seed=8)
    plan = a.plan(POSE)
    points = a.announce(plan)["points"]
    nan = points.copy()
    nan[0, 0] = np.nan
    outside = points.copy()
    outside[1, 1] = 1e9
    for who, where in [(1, points), (0, nan), (0, outside)]:
        with pytest.raises(ValueError):
            b.teammate_plan(who, 0, where)
    with pytest.raises(ValueError):
        b.observe_teammate(1, 0, [[1.0, 1.0]], [0.0])
    with pytest.raises(ValueError):
        b.observe_teammate(0, 0, [[np.nan, 1.0]], [0.0])
    with pytest.raises(ValueError):
        b.teammate_plan(-1, 0, points)
    assert b.teammate_plans == [] and b.n_samples == 0
    twin = robot(1, seed=8)
    assert b.plan(POSE).primitive == twin.plan(POSE).primitive
    lone = Planner(mission=MISSION, seed=1)
    assert lone.robot is None
    with pytest.raises(ValueError):
        lone.teammate_plan(0, 0, points)
    lone_plan = lone.plan(POSE)
    with pytest.raises(ValueError):
        lone.announce(lone_plan)
    with pytest.raises(ValueError):
        b.join_team(3)
    with pytest.raises(ValueError):
        Planner(mission=MISSION).join_team(0, plan_lifetime=0)
    with pytest.raises(ValueError):
        Planner(mission=MISSION).join_team(0, teammate_hotspots="ignored")


def test_a_minimum_separation_keeps_plans_off_a_teammates_plan():
    a = robot(0)
    first = a.plan(POSE)
    message = a.announce(first)
    b = robot(1, seed=5)
    b.teammate_plan(message["robot"], message["decision"], message["points"])
    b.set_min_separation(350.0)
    pose = (4400.0, 5400.0, 0.0)
    kept = b.plan(pose)
    distances = np.linalg.norm(
        kept.waypoints[:, None, :2] - message["points"][None, :, :], axis=2)
    assert distances.min() >= 350.0
    b.set_min_separation(None)
    for bad in [0.0, -1.0, float("nan")]:
        with pytest.raises(ValueError):
            b.set_min_separation(bad)
    with pytest.raises(ValueError):
        Planner(mission=MISSION).set_min_separation(100.0)
