"""pmcts.Planner: the Rust online planner's golden loop, plans, budgets, maps, masks, kinds."""

import json
import math
import pathlib

import numpy as np
import pytest

import pmcts
from pmcts import Plan, Planner, RootChild, planner as planner_module
from pmcts.pareto import non_dominated

# The online loop's golden file, committed with the Rust test that reads it and blesses it
# (crates/pmcts-sim/tests/suite/online_golden.rs, which states the tolerances used below).
GOLDEN = (pathlib.Path(__file__).resolve().parents[2] / "crates" / "pmcts-sim" / "tests" / "data"
          / "online_loop.json")
REAL_TOLERANCE = 1e-9
METRES = 1e-6
START = (1000.0, 1000.0, 0.8)


def golden_field(x, y):
    """The field of crates/pmcts-sim/tests/suite/online_golden.rs, operation for operation (``exp``
    from the C library, as Rust's ``f64::exp``): two Gaussian bumps."""

    def bump(centre_x, centre_y, spread, amplitude):
        dx = x - centre_x
        dy = y - centre_y
        return amplitude * math.exp(-(dx * dx + dy * dy) / (2.0 * spread * spread))

    return bump(7000.0, 7500.0, 1500.0, 1.0) + bump(2500.0, 6000.0, 1000.0, 0.6)


def field(x, y):
    """A NumPy field for the other tests: a bump in the north-east."""
    return np.exp(-((x - 7000.0) ** 2 + (y - 7500.0) ** 2) / (2.0 * 1500.0**2))


def drive(planner, decisions, pose=START, **plan_kwargs):
    """``decisions`` plans, observing ``field`` at every waypoint; returns the plans."""
    plans = []
    for _ in range(decisions):
        plan = planner.plan(pose, **plan_kwargs)
        points = plan.waypoints[:, :2]
        planner.observe(points, field(points[:, 0], points[:, 1]))
        pose = plan.path_end
        plans.append(plan)
    return plans


def small_mission(iterations=60, **extra):
    return {"search": {"iterations": iterations}, **extra}


# --- the same seed gives the same plans as the Rust side ------------------------------------


def test_the_field_matches_the_rust_test():
    # The same pin as `the_field_is_the_documented_one` in Rust.
    second = 0.6 * math.exp(-(4500.0 * 4500.0 + 1500.0 * 1500.0) / 2e6)
    assert golden_field(7000.0, 7500.0) == 1.0 + second


def close(got, expected, tolerance, what):
    assert abs(got - expected) <= tolerance * max(abs(expected), 1.0), (what, got, expected)


def test_the_online_loop_matches_the_rust_golden_file():
    golden = json.loads(GOLDEN.read_text())
    assert (golden["planner"], golden["iterations"], golden["seed"]) == ("pareto_mcts", 100, 11)
    assert golden["planning_shape"] == [30, 30] and golden["start"] == list(START)
    planner = Planner(mission={"search": {"iterations": golden["iterations"]}},
                      planner=golden["planner"], area=golden["area"],
                      planning_shape=golden["planning_shape"], seed=golden["seed"])
    pose = tuple(golden["start"])
    assert len(golden["decisions"]) == 12
    for index, expected in enumerate(golden["decisions"]):
        plan = planner.plan(pose)
        points = plan.waypoints[:, :2]
        planner.observe(points, [golden_field(float(x), float(y)) for x, y in points])
        update = planner.update_model()
        pose = plan.path_end
        got = (plan.primitive, plan.motion, plan.iterations, update,
               [child.primitive for child in plan.pareto_set],
               [(child.primitive, child.visits) for child in plan.root])
        assert got == (expected["primitive"], expected["motion"], expected["iterations"],
                       expected["model_update"], expected["pareto_front"],
                       [(action, visits) for action, visits, _ in expected["root"]]), index
        np.testing.assert_allclose(plan.waypoints, expected["waypoints"], rtol=0, atol=METRES)
        for child, (_, _, mean_return) in zip(plan.root, expected["root"]):
            for got_value, expected_value in zip(child.mean_return, mean_return):
                close(got_value, expected_value, REAL_TOLERANCE, f"decision {index} return")
    final = golden["final"]
    assert planner.n_samples == final["samples"]
    mean, std = planner.estimate(return_std=True)
    rows, cols = golden["planning_shape"]
    x_min, x_max, y_min, y_max = golden["area"]
    dx, dy = (x_max - x_min) / cols, (y_max - y_min) / rows
    squared = sum((mean[r, c] - golden_field(x_min + (c + 0.5) * dx, y_min + (r + 0.5) * dy)) ** 2
                  for r in range(rows) for c in range(cols))
    close(math.sqrt(squared / (rows * cols)), final["rmse"], REAL_TOLERANCE, "rmse")
    close(float(std.mean()), final["mean_std_dev"], REAL_TOLERANCE, "mean std")


# --- plans ----------------------------------------------------------------------------------


def test_a_plan_has_waypoints_a_pareto_set_and_a_time():
    planner = Planner(mission=small_mission(80), seed=3)
    plan = planner.plan(START)
    assert isinstance(plan, Plan) and plan.iterations == 80
    assert 0 <= plan.primitive < planner.n_primitives == 15
    assert 0.0 < plan.elapsed < 60.0 and plan.non_finite_returns == 0
    # Waypoints every 200 m of arc length, the start excluded; the path ends beyond the last.
    waypoints = plan.waypoints
    assert waypoints.dtype == np.float64 and waypoints.shape[1] == 3
    assert len(waypoints) == int(plan.path_length // 200.0)
    steps = np.hypot(*np.diff(np.vstack([START[:2], waypoints[:, :2]]), axis=0).T)
    assert np.all(steps <= 200.0 + 1e-9) and np.all(steps > 100.0)
    assert len(plan.path_end) == 3 and all(math.isfinite(v) for v in plan.path_end)
    # The root: visits add up, the chosen primitive is one of them, the Pareto set is the
    # non-dominated subset of the root's mean returns.
    root = plan.root
    assert all(isinstance(child, RootChild) for child in root)
    assert sum(child.visits for child in root) == plan.iterations
    assert plan.primitive in {child.primitive for child in root}
    returns = np.array([child.mean_return for child in root])
    assert returns.shape == (len(root), 2)
    front = [root[i].primitive for i in non_dominated(returns)]
    assert sorted(child.primitive for child in plan.pareto_set) == sorted(front)
    assert plan.pareto_set[0] in root
    assert repr(plan).startswith(f"Plan(primitive={plan.primitive}, ")
    assert repr(root[0]).startswith(f"RootChild(primitive={root[0].primitive}, visits=")
    # Fresh arrays on each access: changing one changes nothing.
    waypoints[:] = 0.0
    assert np.any(plan.waypoints != 0.0)
    assert Plan.__module__ == RootChild.__module__ == Planner.__module__ == "pmcts.planner"
    assert planner_module.Planner is Planner


def test_the_same_seed_gives_the_same_plans():
    def run(seed):
        planner = Planner(mission=small_mission(), seed=seed)
        return [(p.primitive, p.waypoints.tolist(), [c.primitive for c in p.pareto_set])
                for p in drive(planner, 4)]

    assert run(5) == run(5)


def test_a_budget_given_to_plan_applies_to_that_call_only():
    planner = Planner(mission=small_mission(70), seed=1)
    assert planner.plan(START, iterations=25).iterations == 25
    assert planner.plan(START).iterations == 70
    limited = planner.plan(START, iterations=10**9, time_limit=0.05)
    assert 0 < limited.iterations < 10**9 and limited.primitive is not None
    assert planner.plan(START).iterations == 70
    # A time limit alone: no iteration limit, the mission's budget afterwards.
    assert planner.plan(START, time_limit=0.02).iterations > 0
    assert planner.plan(START, iterations=5).iterations == 5
    assert planner.n_decisions == 6


def test_samples_and_the_estimate():
    planner = Planner(mission=small_mission(), seed=2)
    assert planner.n_samples == 0 and planner.samples.shape == (0, 3)
    before = planner.estimate()
    np.testing.assert_array_equal(before, np.zeros((30, 30)))
    plans = drive(planner, 6)
    samples = planner.samples
    assert samples.shape == (planner.n_samples, 3) == (sum(len(p.waypoints) for p in plans), 3)
    np.testing.assert_array_equal(samples[:, :2], np.vstack([p.waypoints[:, :2] for p in plans]))
    np.testing.assert_allclose(samples[:, 2], field(samples[:, 0], samples[:, 1]))
    # On the planning grid (the default), then on a finer one with the deviation.
    mean = planner.estimate()
    assert mean.shape == (30, 30) and mean.dtype == np.float64
    mean, std = planner.estimate(shape=(60, 80), return_std=True)
    assert mean.shape == std.shape == (60, 80)
    assert np.all(np.isfinite(mean)) and np.all(std >= 0.0)
    # Cell (row, col) of a (60, 80) grid over 10 km: centre x = (col + 0.5) * 125, y = (row +
    # 0.5) * 166.7, row 0 in the south. The mean is close to the field at a sample.
    x, y, value = samples[len(samples) // 2]
    row, col = int(y // (10000.0 / 60)), int(x // (10000.0 / 80))
    assert abs(mean[row, col] - value) < 0.1
    # Far from every sample (the north-west corner) the deviation is larger.
    assert std[row, col] < std[-1, 0]
    # The planning grid's own numbers on its own shape.
    np.testing.assert_array_equal(planner.estimate(shape=(30, 30)), planner.estimate())
    planner.update_model()


def test_observe_accepts_lists_and_empty_batches():
    planner = Planner(mission=small_mission(), seed=0)
    planner.observe([[100.0, 200.0], [300, 400]], [0.5, 1])
    planner.observe(np.empty((0, 2)), np.empty(0))
    np.testing.assert_array_equal(planner.samples, [[100.0, 200.0, 0.5], [300.0, 400.0, 1.0]])


def test_a_mask_keeps_the_robot_off_forbidden_cells():
    # The western third of the planning grid is forbidden (columns 0..9 of 30).
    mask = np.ones((30, 30), dtype=bool)
    mask[:, :10] = False
    planner = Planner(mission=small_mission(), mask=mask, seed=2)
    plans = drive(planner, 6, pose=(5000.0, 1000.0, 1.2))
    for plan in plans:
        assert np.all(plan.waypoints[:, 0] >= 10000.0 / 3.0 - 1e-9), plan.waypoints
    # Row 0 is the south: forbidding the southern half keeps a robot in the north there.
    north = np.ones((30, 30), dtype=bool)
    north[:15, :] = False
    planner = Planner(mission=small_mission(), mask=north.tolist(), seed=4)
    for plan in drive(planner, 4, pose=(5000.0, 8000.0, 0.0)):
        assert np.all(plan.waypoints[:, 1] >= 5000.0 - 1e-9)


def pond(row, col, rows, cols):
    """A 30 x 30 mask (333 m cells) that allows only a pond of rows x cols cells."""
    mask = np.zeros((30, 30), dtype=bool)
    mask[row:row + rows, col:col + cols] = True
    return mask


def test_the_whole_driven_path_stays_on_water_and_a_boxed_in_robot_is_stuck():
    # A lake of 10 x 10 cells: every point of every path (every 5 m) is inside it.
    planner = Planner(mission=small_mission(), mask=pond(10, 10, 10, 10), seed=3)
    low, high = 10 * 10000.0 / 30.0, 20 * 10000.0 / 30.0
    pose = (5000.0, 5000.0, 0.3)
    for _ in range(8):
        plan = planner.plan(pose)
        points = plan.waypoints
        assert np.all((points[:, :2] >= low) & (points[:, :2] <= high)), points
        planner.observe(points[:, :2], field(points[:, 0], points[:, 1]))
        pose = plan.path_end
        assert low < pose[0] < high and low < pose[1] < high
    # A pond of 2 x 2 cells is too small to turn in: StuckError, a PmctsError, and nothing
    # changes.
    planner = Planner(mission=small_mission(), mask=pond(14, 14, 2, 2), seed=3)
    for _ in range(2):
        with pytest.raises(pmcts.StuckError, match=r"stuck at \(5000, 5000"):
            planner.plan((5000.0, 5000.0, 0.0))
    assert issubclass(pmcts.StuckError, pmcts.PmctsError)
    assert planner.n_decisions == 0


def test_without_an_admissible_primitive_the_robot_loiters_then_is_stuck():
    # Primitives 3 km long never fit a 1333 m pond; the 250 m loiter circle does. Its 1571 m
    # are checked every 98.2 m; a loiter step is three of those (at least one 200 m sampling
    # interval): five steps, one sample each, then StuckError.
    mission = small_mission(robot={"primitives": {"lengths": [3000.0]}})
    planner = Planner(mission=mission, mask=pond(13, 13, 4, 4), seed=1)
    pose = (5000.0, 5000.0, 0.0)
    for _ in range(5):
        plan = planner.plan(pose)
        assert plan.motion == "loiter" and plan.primitive is None
        assert plan.path_length == pytest.approx(3 * 2 * math.pi * 250.0 / 16)
        assert plan.waypoints.shape == (1, 3)
        pose = plan.path_end
    with pytest.raises(pmcts.StuckError, match="whole loiter circle"):
        planner.plan(pose)


@pytest.mark.parametrize("pose, words", [
    ((1e9, 0.0, 0.0), "outside the area"),
    ((5000.0, -1.0, 0.0), "outside the area"),
    ((1000.0, 1000.0, 0.0), "masked cell"),
])
def test_a_pose_outside_the_area_or_on_land_is_a_value_error(pose, words):
    planner = Planner(mission=small_mission(), mask=pond(10, 10, 10, 10), seed=1)
    with pytest.raises(ValueError, match=words):
        planner.plan(pose)
    assert planner.n_decisions == 0


def test_area_and_planning_shape():
    planner = Planner(mission=small_mission(), area=[-2000.0, 3000.0, 100.0, 4100.0],
                      planning_shape=[16, 20], seed=0)
    assert planner.area == (-2000.0, 3000.0, 100.0, 4100.0)
    assert planner.planning_shape == (16, 20)
    assert planner.estimate().shape == (16, 20)
    for plan in drive(planner, 3, pose=(0.0, 2000.0, 0.0)):
        assert np.all((plan.waypoints[:, 0] >= -2000.0) & (plan.waypoints[:, 0] <= 3000.0))
        assert np.all((plan.waypoints[:, 1] >= 100.0) & (plan.waypoints[:, 1] <= 4100.0))
    assert repr(planner) == ("Planner(planner='pareto_mcts', area=(-2000.0, 3000.0, 100.0, "
                             "4100.0), planning_shape=(16, 20), n_samples="
                             f"{planner.n_samples}, n_decisions=3)")


@pytest.mark.parametrize(
    "planner, n_objectives",
    [
        ("pareto_mcts", 2),
        ("information_mcts", 1),
        ("ucb_mcts", 1),
        ("weighted_sum_mcts", 1),
        ({"kind": "pareto_mcts", "chooser": {"most_informative_first": 400}}, 2),
        ({"kind": "ucb_mcts", "delta": 0.2, "beta_scale": 0.5}, 1),
        ({"kind": "weighted_sum_mcts", "weights": [1.0, 0.0], "name": "info_only"}, 1),
    ],
)
def test_every_mcts_planner_kind_plans(planner, n_objectives):
    online = Planner(mission=small_mission(40), planner=planner, seed=6)
    plans = drive(online, 2)
    for plan in plans:
        assert plan.iterations == 40 and plan.primitive is not None
        assert all(child.mean_return.shape == (n_objectives,) for child in plan.root)
    kind = planner if isinstance(planner, str) else planner["kind"]
    assert online.planner["kind"] == kind


def test_the_lawnmower_sweeps_without_a_search():
    planner = Planner(planner={"kind": "lawnmower", "spacing": 500.0}, seed=0)
    plans = drive(planner, 3)
    for plan in plans:
        assert plan.primitive is None and plan.iterations == 0
        assert plan.root == [] and plan.pareto_set == [] and len(plan.waypoints) > 0
    # A budget is accepted and ignored.
    assert planner.plan(plans[-1].path_end, iterations=5).iterations == 0


def test_settings_round_trip():
    mission = {"sample_budget": 300, "search": {"iterations": 77, "max_depth": 2},
               "robot": {"turning_radius": 200.0, "primitives": {"n_headings": 3}},
               "gp": {"kernel": "matern52", "refit_every": 2, "refit_min_samples": 5}}
    planner = Planner(mission=mission, planner={"kind": "pareto_mcts", "chooser": "uniform"})
    resolved = planner.mission
    assert resolved["sample_budget"] == 300 and resolved["search"]["iterations"] == 77
    assert resolved["search"]["max_depth"] == 2 and resolved["gp"]["kernel"] == "matern52"
    assert resolved["robot"]["sampling_interval"] == 200.0  # a default, filled in
    assert planner.n_primitives == 9  # 3 headings x the 3 default lengths
    assert planner.planner == {"kind": "pareto_mcts", "name": None, "chooser": "uniform"}
    # The resolved settings build the same planner.
    again = Planner(mission=resolved, planner=planner.planner)
    assert again.mission == resolved
    # Refits every 2 decisions once 5 samples are in: the loop still runs, update_model too.
    drive(again, 5)
    again.update_model()
    assert again.n_decisions == 5


def test_a_spent_sample_budget_gives_a_fallback_plan():
    # Past mission.sample_budget the search has nothing to score (documented): the first
    # admissible primitive, not a loiter.
    planner = Planner(mission={"sample_budget": 5, "search": {"iterations": 30}}, seed=0)
    planner.observe(np.random.default_rng(0).uniform(0.0, 10000.0, (6, 2)), np.ones(6))
    plan = planner.plan(START)
    assert plan.root == [] and plan.pareto_set == []
    assert 0 <= plan.primitive < planner.n_primitives and len(plan.waypoints) > 0
    assert plan.motion == "primitive"


def test_predict_at_points_matches_the_estimate_and_adds_the_noise():
    planner = pmcts.Planner(mission={"search": {"iterations": 40}}, seed=2)
    points = np.array([[500.0 + 230.0 * i, 9000.0 - 200.0 * i] for i in range(30)])
    planner.observe(points, np.sin(points[:, 0] / 2000.0))
    mean, std = planner.estimate(shape=(6, 8), return_std=True)
    xs = (np.arange(8) + 0.5) * 10_000.0 / 8
    ys = (np.arange(6) + 0.5) * 10_000.0 / 6
    centres = np.array([[x, y] for y in ys for x in xs])
    got_mean, got_std = planner.predict(centres, return_std=True)
    np.testing.assert_allclose(got_mean, mean.ravel(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(got_std, std.ravel(), rtol=0, atol=1e-12)
    _, noisy = planner.predict(centres, return_std=True, include_noise=True)
    assert np.all(noisy > got_std)
    assert planner.predict(centres).shape == (48,)
    with pytest.raises(ValueError):
        planner.predict([[np.nan, 1.0]])
    with pytest.raises(ValueError):
        planner.predict([1.0, 2.0, 3.0])
