"""What a robot's control loop relies on from pmcts.Planner: bad input is refused and changes
nothing, a failed refit is reported and planning goes on, a deadline-bound plan defers refits,
and a saved planner comes back bit for bit after a restart."""

import numpy as np
import pytest

import pmcts
from pmcts import Planner

START = (1500.0, 1500.0, 0.8)


def mission(**gp):
    return {"search": {"iterations": 60},
            "gp": {"refit_every": 2, "refit_min_samples": 6, "refit_max_iterations": 10, **gp}}


def field(points):
    x, y = points[:, 0], points[:, 1]
    return np.exp(-((x - 7000.0) ** 2 + (y - 6500.0) ** 2) / (2.0 * 1500.0**2))


def drive(planner, decisions, pose=START, **plan_kwargs):
    """Plan, observe the field along the plan, update the model; returns the plans and the
    last pose."""
    plans = []
    for _ in range(decisions):
        plan = planner.plan(pose, **plan_kwargs)
        points = plan.waypoints[:, :2]
        planner.observe(points, field(points))
        planner.update_model()
        pose = plan.path_end
        plans.append(plan)
    return plans, pose


def summary(plan):
    """Everything of a plan but its wall time."""
    return (plan.primitive, plan.motion, plan.waypoints.tolist(), plan.iterations,
            [(c.primitive, c.visits, c.mean_return.tolist()) for c in plan.root],
            [c.primitive for c in plan.pareto_set], plan.model_update)


@pytest.mark.parametrize("points, values, words", [
    ([[2000.0, 2000.0], [1e9, 0.0]], [0.1, 0.2], "sample 1, .* outside the area"),
    ([[2000.0, 2000.0], [-0.5, 10.0]], [0.1, 0.2], "outside the area"),
    ([[2000.0, 2000.0], [np.nan, 3.0]], [0.1, 0.2], "sample 1"),
    ([[2000.0, 2000.0]], [np.inf], "not finite"),
    ([[2000.0, 2000.0], [3000.0, 3000.0]], [0.1], "shape"),
    ([[3000.0, 4000.0], [3100.0, 4000.0], [3200.0, 4000.0]], [7e307, -7e307, 7e307], "overflow"),
])
def test_bad_samples_are_refused_whole_and_change_nothing(points, values, words):
    planner = Planner(mission=mission(), seed=1)
    _, pose = drive(planner, 2)
    samples, before = planner.samples, planner.estimate(return_std=True)
    with pytest.raises(ValueError, match=words):
        planner.observe(points, values)
    np.testing.assert_array_equal(planner.samples, samples)
    after = planner.estimate(return_std=True)
    np.testing.assert_array_equal(after[0], before[0])
    np.testing.assert_array_equal(after[1], before[1])
    # The planner goes on as a twin that was never offered the batch.
    twin = Planner(mission=mission(), seed=1)
    drive(twin, 2)
    assert [summary(p) for p in drive(planner, 2, pose)[0]] == \
        [summary(p) for p in drive(twin, 2, pose)[0]]


def test_a_pose_outside_the_world_is_refused():
    planner = Planner(mission=mission(), seed=1)
    with pytest.raises(ValueError, match=r"\(1000000000, 0, 0\) lies outside the area"):
        planner.plan((1e9, 0.0, 0.0))
    assert planner.n_decisions == 0


def test_a_failed_refit_is_reported_and_planning_goes_on():
    planner = Planner(mission=mission(refit_every=1), seed=3)
    points = np.array([[1000.0 + 900.0 * i, 2000.0 + 500.0 * i] for i in range(8)])
    planner.observe(points, [1e200 if i % 2 == 0 else -1e200 for i in range(8)])
    first = planner.plan(START)
    assert first.model_update == "not_due" and first.model_update_error is None
    assert planner.update_model() == "refit_failed"
    second = planner.plan(first.path_end)
    third = planner.plan(second.path_end)
    assert third.model_update == "refit_failed"
    assert "hyperparameter search failed" in third.model_update_error
    assert third.primitive is not None


def test_a_deadline_bound_plan_defers_the_refit_to_update_model():
    planner = Planner(mission=mission(), seed=4)
    pose = START
    for _ in range(2):
        plan = planner.plan(pose)
        points = plan.waypoints[:, :2]
        planner.observe(points, field(points))
        pose = plan.path_end
    deferred = planner.plan(pose, iterations=10**9, time_limit=0.02)
    assert deferred.model_update == "deferred" and deferred.iterations > 0
    assert planner.update_model() == "applied"
    assert planner.update_model() == "not_due"


def test_a_saved_planner_plans_bit_for_bit_as_the_one_that_never_stopped(tmp_path):
    mask = np.ones((30, 30), dtype=bool)
    mask[:, :8] = False
    mask[12:18, 14:20] = False
    original = Planner(mission=mission(), mask=mask, seed=5)
    _, pose = drive(original, 4, pose=(4000.0, 1500.0, 1.2))
    path = tmp_path / "planner.bin"
    original.save(path)
    restored = Planner.load(str(path))
    assert restored.n_samples == original.n_samples
    assert restored.n_decisions == original.n_decisions
    assert restored.mission == original.mission and restored.planner == original.planner
    assert restored.area == original.area and restored.planning_shape == (30, 30)
    np.testing.assert_array_equal(restored.estimate(), original.estimate())
    expected, _ = drive(original, 5, pose)
    got, _ = drive(restored, 5, pose)
    assert [summary(p) for p in got] == [summary(p) for p in expected]
    np.testing.assert_array_equal(restored.samples, original.samples)


def test_a_damaged_save_is_an_error_naming_the_file(tmp_path):
    planner = Planner(mission=mission(), seed=6)
    drive(planner, 2)
    path = tmp_path / "planner.bin"
    planner.save(path)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x10
    path.write_bytes(bytes(data))
    with pytest.raises(pmcts.PmctsError, match="planner.bin.*checksum"):
        Planner.load(path)
    path.write_bytes(bytes(data[: len(data) // 3]))
    with pytest.raises(pmcts.PmctsError, match="planner.bin"):
        Planner.load(path)
    with pytest.raises(ValueError, match="reuse_tree"):
        Planner(mission={"search": {"reuse_tree": True}}).save(tmp_path / "tree.bin")
