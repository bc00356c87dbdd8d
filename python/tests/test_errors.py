"""Bad input raises a clear Python exception; nothing panics across the boundary."""

import re

import numpy as np
import pytest

from pmcts import GaussianProcess, Planner, PmctsError
from pmcts.pareto import hypervolume, non_dominated

X = np.array([[0.0, 0.0], [1.0, 0.5], [0.2, 1.0]])
Y = np.array([0.1, 0.7, -0.3])


@pytest.fixture
def fitted():
    return GaussianProcess().fit(X, Y)


def raises(kind, *fragments):
    """``pytest.raises`` whose message must contain every fragment (case-insensitive)."""
    pattern = "".join(f"(?=.*{re.escape(f)})" for f in fragments)
    return pytest.raises(kind, match=re.compile(pattern, re.IGNORECASE | re.DOTALL))


# --- GaussianProcess: construction ---------------------------------------------------------


def test_unknown_kernel():
    with raises(ValueError, "unknown kernel 'gaussian'", "rbf", "matern52"):
        GaussianProcess("gaussian")


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"signal_variance": -1.0}, "SignalVariance"),
        ({"signal_variance": 0.0}, "SignalVariance"),
        ({"signal_variance": np.nan}, "SignalVariance"),
        ({"noise_variance": -1e-3}, "NoiseVariance"),
        ({"noise_variance": np.inf}, "NoiseVariance"),
        ({"length_scale": -2.0}, "LengthScale"),
        ({"length_scale": [1.0, -2.0]}, "LengthScale { index: 1 }"),
    ],
)
def test_invalid_hyperparameters(kwargs, fragment):
    with raises(ValueError, "invalid hyperparameter", fragment):
        GaussianProcess(**kwargs)


@pytest.mark.parametrize(
    "length_scale, kind, fragments",
    [
        ([[1.0, 2.0]], ValueError, ["length_scale", "(d,)", "(1, 2)"]),
        ([], ValueError, ["length_scale", "non-empty", "(0,)"]),
        ("long", TypeError, ["length_scale", "real numbers", "<U4"]),
        ([1.0, "a"], TypeError, ["length_scale", "real numbers"]),
    ],
)
def test_invalid_length_scale_shapes_and_types(length_scale, kind, fragments):
    with raises(kind, *fragments):
        GaussianProcess(length_scale=length_scale)


def test_non_numeric_scalar_arguments():
    with pytest.raises(TypeError, match="signal_variance"):
        GaussianProcess(signal_variance="big")


# --- GaussianProcess: fit, predict, add_samples --------------------------------------------


@pytest.mark.parametrize(
    "x, y, fragments",
    [
        (X[:, 0], Y, ["X", "2-D", "(n, d)", "(3,)"]),
        (X[None], Y, ["X", "2-D", "(1, 3, 2)"]),
        (np.empty((3, 0)), Y, ["X", "at least one column"]),
        (X, Y[:2], ["y", "(n,) with n = X.shape[0] = 3", "(2,)"]),
        (X, Y[:, None], ["y", "1-D", "(3, 1)"]),
        (X, 1.0, ["y", "1-D", "()"]),
        ([[0.0, 1.0], [1.0]], Y[:2], ["X", "not a rectangular array"]),
    ],
)
def test_fit_wrong_shapes(x, y, fragments):
    with raises(ValueError, *fragments):
        GaussianProcess().fit(x, y)


def test_fit_ard_dimension_mismatch():
    with raises(ValueError, "X has 2 columns", "length_scale has 3 entries"):
        GaussianProcess(length_scale=[1.0, 1.0, 1.0]).fit(X, Y)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_fit_non_finite(bad):
    x = X.copy()
    x[2, 1] = bad
    with raises(ValueError, "input of sample 2", "NaN or infinite"):
        GaussianProcess().fit(x, Y)
    y = Y.copy()
    y[1] = bad
    with raises(ValueError, "target of sample 1", "NaN or infinite"):
        GaussianProcess().fit(X, y)


@pytest.mark.parametrize(
    "x, fragments",
    [
        (np.array([["a", "b"], ["c", "d"], ["e", "f"]]), ["X", "real numbers", "<U1"]),
        (X.astype(object), ["X", "real numbers", "dtype('O')"]),
        (X.astype(complex), ["X", "real numbers", "complex"]),
        ([[None, 1.0], [2.0, 3.0], [4.0, 5.0]], ["X", "real numbers", "dtype('O')"]),
    ],
)
def test_fit_wrong_dtypes(x, fragments):
    with raises(TypeError, *fragments):
        GaussianProcess().fit(x, Y)
    with raises(TypeError, "y", "real numbers"):
        GaussianProcess().fit(X, ["0.1", "0.7", "-0.3"])


def test_predict_wrong_inputs(fitted):
    with raises(ValueError, "X", "(m, 2)", "fitted on 2 input dimensions", "(4, 3)"):
        fitted.predict(np.zeros((4, 3)))
    with raises(ValueError, "X", "(m, 2)", "(2,)"):
        fitted.predict([0.0, 0.0])
    with raises(ValueError, "input of sample 1", "NaN"):
        fitted.predict([[0.0, 0.0], [np.nan, 0.0]], return_std=True)
    with raises(TypeError, "X", "real numbers"):
        fitted.predict([["x", "y"]])


def test_add_samples_wrong_inputs_leave_the_model_unchanged(fitted):
    before = fitted.predict(X)
    with raises(ValueError, "X", "(m, 2)", "(1, 3)"):
        fitted.add_samples([[0.0, 0.0, 0.0]], [1.0])
    with raises(ValueError, "y", "(n,) with n = X.shape[0] = 1"):
        fitted.add_samples([[0.0, 0.0]], [1.0, 2.0])
    with raises(ValueError, "target of sample 0", "NaN"):
        fitted.add_samples([[0.5, 0.5]], [np.nan])
    assert fitted.n_samples == 3
    np.testing.assert_array_equal(fitted.predict(X), before)


def test_not_fitted():
    gp = GaussianProcess()
    with raises(PmctsError, "not fitted", "fit(X, y)"):
        gp.predict(X)
    with raises(PmctsError, "not fitted"):
        gp.add_samples(X, Y)
    with raises(PmctsError, "not fitted"):
        gp.fit_hyperparameters()
    assert issubclass(PmctsError, Exception) and not issubclass(PmctsError, ValueError)
    assert PmctsError.__module__ == "pmcts"


def test_overflowing_variances_are_rejected():
    # pmcts_gp scales its jitter by signal + noise variance; an infinite sum would never stop
    # escalating, so the binding refuses it up front.
    with raises(ValueError, "overflows to infinity"):
        GaussianProcess(signal_variance=1e308, noise_variance=1e308)


def test_a_kernel_matrix_that_stays_singular_is_a_pmcts_error():
    # A length scale so small that the scaled inputs overflow: the kernel matrix is NaN, and
    # no jitter makes it positive definite.
    gp = GaussianProcess(length_scale=1e-310)
    with raises(PmctsError, "not positive definite", "largest jitter"):
        gp.fit([[1.0], [2.0]], [0.0, 1.0])
    assert gp.n_samples == 0


# --- fit_hyperparameters -------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, fragments",
    [
        ({"bounds": {"lengthscale": (1.0, 2.0)}}, ["unknown bound 'lengthscale'", "length_scale"]),
        ({"bounds": {"length_scale": (2.0, 1.0)}}, ["bounds['length_scale']", "lower <= upper"]),
        ({"bounds": {"noise_variance": (0.0, 1.0)}}, ["bounds['noise_variance']", "> 0"]),
        ({"bounds": {"signal_variance": (1.0, np.inf)}}, ["bounds['signal_variance']", "finite"]),
        ({"bounds": {"signal_variance": (1.0, 1e200)}}, ["bounds['signal_variance']", "1e150"]),
        ({"bounds": {"signal_variance": 3.0}}, ["bounds['signal_variance']", "pair"]),
        ({"max_iterations": 0}, ["max_iterations"]),
        ({"max_iterations": -5}, ["max_iterations", ">= 0"]),
        ({"restarts": -1}, ["restarts", ">= 0"]),
        ({"seed": -1}, ["seed", "2**64"]),
        ({"seed": 2**64}, ["seed", "2**64"]),
    ],
)
def test_fit_hyperparameters_invalid_settings(fitted, kwargs, fragments):
    before = (fitted.signal_variance, fitted.length_scale, fitted.noise_variance)
    with raises(ValueError, *fragments):
        fitted.fit_hyperparameters(**kwargs)
    assert (fitted.signal_variance, fitted.length_scale, fitted.noise_variance) == before


# --- pareto ----------------------------------------------------------------------------------


@pytest.mark.parametrize("function", [non_dominated, lambda p: hypervolume(p, [0.0, 0.0])])
def test_pareto_points_shapes_and_dtypes(function):
    with raises(ValueError, "points", "(n, d)", "(3,)"):
        function([1.0, 2.0, 3.0])
    with raises(ValueError, "points", "(n, d)", "(1, 1, 2)"):
        function([[[1.0, 2.0]]])
    with raises(TypeError, "points", "real numbers"):
        function([["a", "b"]])
    with raises(TypeError, "points", "real numbers", "dtype('O')"):
        function(np.array([[1.0, 2.0]], dtype=object))


def test_non_dominated_rejects_nan_and_zero_objectives():
    with raises(ValueError, "point 1", "NaN"):
        non_dominated([[1.0, 2.0], [np.nan, 0.0], [0.0, 3.0]])
    with raises(ValueError, "number of objectives must be at least 1"):
        non_dominated(np.empty((3, 0)))


@pytest.mark.parametrize(
    "points, reference, fragments",
    [
        ([[1.0, 2.0]], [0.0, 0.0, 0.0], ["reference point has 3 coordinates, expected 2"]),
        ([[1.0, 2.0]], [[0.0, 0.0]], ["reference", "1-D", "(1, 2)"]),
        ([[1.0, 2.0]], 0.0, ["reference", "1-D", "()"]),
        ([[1.0, 2.0]], [0.0, np.nan], ["reference point has a NaN or infinite coordinate"]),
        ([[1.0, 2.0]], [-np.inf, 0.0], ["reference point has a NaN or infinite coordinate"]),
        ([[1.0, 2.0], [np.nan, 1.0]], [0.0, 0.0], ["point 1 has a NaN or infinite coordinate"]),
        ([[1.0, np.inf]], [0.0, 0.0], ["point 0 has a NaN or infinite coordinate"]),
        ([[1.0, 2.0, 3.0, 4.0]], [0.0] * 4, ["implemented for 1, 2 and 3 objectives, not 4"]),
        (np.empty((2, 0)), np.empty(0), ["number of objectives must be at least 1"]),
    ],
)
def test_hypervolume_invalid_input(points, reference, fragments):
    with raises(ValueError, *fragments):
        hypervolume(points, reference)


def test_hypervolume_reference_dtype():
    with raises(TypeError, "reference", "real numbers"):
        hypervolume([[1.0, 2.0]], ["0", "0"])


# --- Planner: construction -------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, kind, fragments",
    [
        ({"planner": "pareto"}, ValueError, ["planner", "unknown variant `pareto`",
                                              "pareto_mcts", "lawnmower"]),
        ({"planner": {"chooser": "uniform"}}, ValueError, ["planner", "missing field `kind`"]),
        ({"planner": {"kind": "pareto_mcts", "chooserr": "uniform"}}, ValueError,
         ["planner.chooserr", "unknown field `chooserr`", "chooser"]),
        ({"planner": {"kind": "pareto_mcts", "chooser": {"most_informative_first": -1}}},
         ValueError, ["planner.chooser", "invalid value", "-1"]),
        ({"planner": {"kind": "weighted_sum_mcts", "weights": [1.0]}}, ValueError,
         ["planner.weights", "invalid length 1"]),
        ({"planner": {"kind": "ucb_mcts", "delta": 2.0}}, ValueError,
         ["planner.delta", "must be in (0, 1), got 2"]),
        ({"planner": 3}, TypeError, ["planner must be a kind", "int"]),
        ({"mission": {"sample_budgett": 3}}, ValueError,
         ["mission", "unknown field `sample_budgett`", "sample_budget"]),
        ({"mission": {"search": {"iteratons": 3}}}, ValueError,
         ["mission.search", "unknown field `iteratons`", "iterations"]),
        ({"mission": {"search": {"iterations": "many"}}}, ValueError,
         ["mission.search.iterations", "invalid type", "many"]),
        ({"mission": {"search": {"iterations": 2.5}}}, ValueError,
         ["mission.search.iterations", "invalid type"]),
        ({"mission": {"search": {"iterations": 0}}}, ValueError, ["mission.search.iterations"]),
        ({"mission": {"sample_budget": 0}}, ValueError, ["mission.sample_budget", "> 0", "0"]),
        ({"mission": {"gp": {"kernel": "gaussian"}}}, ValueError,
         ["mission.gp.kernel", "unknown variant `gaussian`", "matern52"]),
        ({"mission": {"robot": {"turning_radius": -1.0}}}, ValueError,
         ["mission.robot.turning_radius"]),
        ({"mission": {"robot": {"turning_radius": float("nan")}}}, ValueError,
         ["mission", "JSON cannot represent", "NaN"]),
        ({"mission": {"search": {"iterations": np.int64(5)}}}, TypeError,
         ["mission", "JSON values", "int64"]),
        ({"mission": "sample_budget = 3"}, TypeError, ["mission must be None or a dict", "str"]),
        ({"area": (0.0, 1.0, 0.0)}, ValueError, ["area", "(x_min, x_max, y_min, y_max)", "3"]),
        ({"area": (0.0, -1.0, 0.0, 1.0)}, ValueError, ["area", "x_min < x_max"]),
        ({"area": (0.0, np.inf, 0.0, 1.0)}, ValueError, ["area", "finite"]),
        ({"area": "square"}, TypeError, ["area"]),
        ({"planning_shape": (1, 30)}, ValueError, ["planning_shape", ">= 2", "[1, 30]"]),
        ({"planning_shape": (30,)}, ValueError, ["planning_shape", "(rows, cols)"]),
        ({"planning_shape": (-3, 30)}, ValueError, ["planning_shape"]),
        ({"planning_shape": (200, 200)}, ValueError, ["planning_shape", "40000 cells", "1 GiB"]),
        ({"planning_shape": (30.0, 30.0)}, TypeError, []),
        ({"seed": -1}, ValueError, ["seed", "2**64"]),
        ({"seed": 2**64}, ValueError, ["seed", "2**64"]),
    ],
)
def test_planner_invalid_settings(kwargs, kind, fragments):
    with raises(kind, *fragments):
        Planner(**kwargs)


@pytest.mark.parametrize(
    "mask, kind, fragments",
    [
        (np.ones((30, 29), dtype=bool), ValueError, ["mask", "planning_shape", "(30, 30)",
                                                     "(30, 29)"]),
        (np.ones(900, dtype=bool), ValueError, ["mask", "(900,)"]),
        (np.ones((30, 30)), TypeError, ["mask must be a bool array", "float64"]),
        (np.ones((30, 30), dtype=int).tolist(), TypeError, ["mask must be a bool array"]),
        (np.zeros((30, 30), dtype=bool), ValueError, ["mask", "allows no cell"]),
        ([[True, False], [True]], ValueError, ["mask", "not a rectangular array"]),
    ],
)
def test_planner_invalid_masks(mask, kind, fragments):
    with raises(kind, *fragments):
        Planner(mask=mask)


# --- Planner: observe, plan, estimate ---------------------------------------------------------


@pytest.fixture
def online():
    return Planner(mission={"search": {"iterations": 20}})


@pytest.mark.parametrize(
    "points, values, kind, fragments",
    [
        ([[0.0, 0.0, 0.0]], [1.0], ValueError, ["points", "(n, 2)", "(1, 3)"]),
        ([0.0, 0.0], [1.0], ValueError, ["points", "2-D", "(2,)"]),
        ([[0.0, 0.0], [1.0, 1.0]], [1.0], ValueError,
         ["values", "(n,) with n = points.shape[0] = 2", "(1,)"]),
        ([[0.0, 0.0]], [[1.0]], ValueError, ["values", "1-D", "(1, 1)"]),
        ([[0.0, 0.0], [np.nan, 1.0]], [1.0, 2.0], ValueError, ["observe", "sample 1",
                                                                "not finite"]),
        ([[0.0, 0.0], [1.0, 1.0]], [1.0, np.inf], ValueError, ["observe", "sample 1"]),
        ([["a", "b"]], [1.0], TypeError, ["points", "real numbers"]),
        ([[0.0, 0.0]], ["1.0"], TypeError, ["values", "real numbers"]),
        ([[0.0, 0.0]], [1.0 + 2.0j], TypeError, ["values", "real numbers", "complex"]),
    ],
)
def test_observe_invalid_input_adds_nothing(online, points, values, kind, fragments):
    online.observe([[5.0, 5.0]], [0.5])
    with raises(kind, *fragments):
        online.observe(points, values)
    np.testing.assert_array_equal(online.samples, [[5.0, 5.0, 0.5]])


@pytest.mark.parametrize(
    "args, kwargs, kind, fragments",
    [
        (((1000.0, 1000.0),), {}, ValueError, ["pose must be (x, y, theta)"]),
        (((1000.0, np.nan, 0.0),), {}, ValueError, ["pose", "finite", "nan"]),
        (((1000.0, 1000.0, np.inf),), {}, ValueError, ["pose", "finite"]),
        (("north",), {}, TypeError, []),
        (((1000.0, 1000.0, 0.0),), {"iterations": 0}, ValueError, ["iterations", "[1, 2**64)"]),
        (((1000.0, 1000.0, 0.0),), {"iterations": -5}, ValueError, ["iterations", "-5"]),
        (((1000.0, 1000.0, 0.0),), {"iterations": 2**64}, ValueError, ["iterations"]),
        (((1000.0, 1000.0, 0.0),), {"time_limit": 0.0}, ValueError, ["time_limit", "> 0"]),
        (((1000.0, 1000.0, 0.0),), {"time_limit": -1.0}, ValueError, ["time_limit"]),
        (((1000.0, 1000.0, 0.0),), {"time_limit": np.nan}, ValueError, ["time_limit"]),
        (((1000.0, 1000.0, 0.0),), {"time_limit": np.inf}, ValueError, ["time_limit"]),
        (((1000.0, 1000.0, 0.0),), {"time_limit": 1e300}, ValueError, ["time_limit"]),
        (((1000.0, 1000.0, 0.0),), {"iterations": 2.0}, TypeError, []),
    ],
)
def test_plan_invalid_input(online, args, kwargs, kind, fragments):
    with raises(kind, *fragments):
        online.plan(*args, **kwargs)
    assert online.n_decisions == 0
    # The mission's budget is intact.
    assert online.plan((1000.0, 1000.0, 0.0)).iterations == 20


@pytest.mark.parametrize("pose", [(1e300, -1e300, 0.0), (-1e9, 1e9, -3.0)])
def test_plan_from_a_pose_outside_the_area_is_a_value_error(online, pose):
    with raises(ValueError, "pose", "outside the area", "[0, 10000]"):
        online.plan(pose)
    assert online.n_decisions == 0


def test_plan_with_an_extreme_heading_inside_the_area_plans(online):
    plan = online.plan((5e3, 5e3, 1e300))
    assert plan.primitive is not None and plan.motion == "primitive"


@pytest.mark.parametrize(
    "shape, fragments",
    [
        ((0, 5), ["shape", ">= 1", "[0, 5]"]),
        ((5,), ["shape", "(rows, cols)"]),
        ((5000, 5000), ["shape", "16777216 cells"]),
    ],
)
def test_estimate_invalid_shapes(online, shape, fragments):
    with raises(ValueError, *fragments):
        online.estimate(shape=shape)
