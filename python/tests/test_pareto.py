"""pmcts.pareto against brute-force NumPy and hand-computed volumes."""

import itertools

import numpy as np
import pytest

from pmcts import pareto
from pmcts.pareto import hypervolume, non_dominated


def brute_force_non_dominated(points):
    """Rows that no other row dominates (maximisation), by the definition."""
    points = np.asarray(points, dtype=float)
    at_least = np.all(points[:, None, :] >= points[None, :, :], axis=-1)
    better = np.any(points[:, None, :] > points[None, :, :], axis=-1)
    dominates = at_least & better  # dominates[j, i]: row j dominates row i
    return np.flatnonzero(~dominates.any(axis=0))


@pytest.mark.parametrize("n_objectives", [1, 2, 3, 4])
@pytest.mark.parametrize("n_points", [0, 1, 7, 33, 200])
@pytest.mark.parametrize("values", ["continuous", "ties"])
def test_non_dominated_matches_brute_force(n_objectives, n_points, values):
    # More than 32 points with two objectives takes the O(n log n) sweep; ties and duplicates
    # are where the sweep and the definition could part.
    rng = np.random.default_rng(1000 * n_objectives + n_points)
    if values == "continuous":
        points = rng.standard_normal((n_points, n_objectives))
    else:
        points = rng.integers(0, 4, size=(n_points, n_objectives)).astype(float)
    got = non_dominated(points)
    assert got.dtype == np.int64 and got.ndim == 1
    np.testing.assert_array_equal(got, brute_force_non_dominated(points))


def test_non_dominated_convention_is_maximisation():
    points = [[1.0, 5.0], [2.0, 2.0], [1.0, 1.0], [3.0, 1.0]]
    np.testing.assert_array_equal(non_dominated(points), [0, 1, 3])
    # Minimising is maximising the negation.
    np.testing.assert_array_equal(non_dominated(-np.asarray(points)), [2])
    # Duplicates of a front point are all kept; infinities compare as usual.
    np.testing.assert_array_equal(non_dominated([[1, 1], [1, 1], [0, 0]]), [0, 1])
    np.testing.assert_array_equal(non_dominated([[np.inf, 0.0], [5.0, 1.0], [-np.inf, 9]]),
                                  [0, 1, 2])
    np.testing.assert_array_equal(non_dominated([[np.inf, 1.0], [5.0, 1.0]]), [0])
    assert non_dominated.__module__ == "pmcts.pareto"
    assert pareto.non_dominated is non_dominated


@pytest.mark.parametrize(
    "points, reference, expected",
    [
        ([[2.0, 3.0]], [0.0, 0.0], 6.0),
        ([[2.0, 1.0], [1.0, 2.0]], [0.0, 0.0], 3.0),
        # A staircase: strips of height 3, 2 and 1.
        ([[1.0, 3.0], [2.0, 2.0], [3.0, 1.0]], [0.0, 0.0], 6.0),
        # A dominated point and a duplicate add nothing.
        ([[1.0, 3.0], [2.0, 2.0], [3.0, 1.0], [1.0, 1.0], [2.0, 2.0]], [0.0, 0.0], 6.0),
        ([[3.0, 3.0]], [1.0, 2.0], 2.0),
        ([[-1.0, -1.0]], [-2.0, -3.0], 2.0),
        # Points that do not beat the reference in every objective contribute nothing.
        ([[3.0, -1.0], [0.0, 5.0]], [0.0, 0.0], 0.0),
        ([[4.0, 4.0]], [5.0, 5.0], 0.0),
        (np.empty((0, 2)), [0.0, 0.0], 0.0),
        ([[1.0], [3.0], [2.0]], [0.5], 2.5),
        ([[1.0, 1.0, 1.0]], [0.0, 0.0, 0.0], 1.0),
        # Three boxes of volume 2 overlapping pairwise (and all three) in the unit cube.
        ([[2.0, 1.0, 1.0], [1.0, 2.0, 1.0], [1.0, 1.0, 2.0]], [0.0, 0.0, 0.0], 4.0),
    ],
)
def test_hypervolume_hand_computed(points, reference, expected):
    assert hypervolume(points, reference) == pytest.approx(expected, rel=1e-12, abs=1e-12)


def grid_hypervolume(points, reference_value, side):
    """Exact hypervolume of integer points above the reference ``(r, ..., r)``: the number of
    unit cells of the grid whose upper corner some point weakly dominates."""
    n_objectives = points.shape[1]
    count = 0
    for cell in itertools.product(range(side), repeat=n_objectives):
        upper = reference_value + np.asarray(cell) + 1
        if np.any(np.all(points >= upper, axis=1)):
            count += 1
    return float(count)


@pytest.mark.parametrize("n_objectives", [2, 3])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_hypervolume_matches_cell_count(n_objectives, seed):
    rng = np.random.default_rng(seed)
    points = rng.integers(-1, 7, size=(12, n_objectives)).astype(float)
    expected = grid_hypervolume(points, -1.0, 8)
    assert hypervolume(points, [-1.0] * n_objectives) == expected
