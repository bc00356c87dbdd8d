//! `pmcts.pareto`: non-dominated rows and exact hypervolume (`pmcts_core::pareto`).
//!
//! Every objective is **maximised**, as in the Rust crate: row `a` dominates row `b` when
//! `a >= b` in every column and `a > b` in at least one.

use numpy::PyArray1;
use pmcts_core::pareto::{hypervolume as core_hypervolume, try_non_dominated};
use pyo3::prelude::*;

use crate::convert::{first_nan_row, indices_to_numpy, matrix, vector};
use crate::errors::{IntoPyResult, value_error};

/// Registers the items of `pmcts.pareto` in `module`.
pub(crate) fn register(module: &Bound<'_, PyModule>) -> PyResult<()> {
    module.add_function(wrap_pyfunction!(non_dominated, module)?)?;
    module.add_function(wrap_pyfunction!(hypervolume, module)?)?;
    Ok(())
}

/// Indices of the non-dominated rows (the Pareto front), every objective maximised.
///
/// Row ``a`` dominates row ``b`` when ``a[j] >= b[j]`` for every column ``j`` and
/// ``a[j] > b[j]`` for at least one. A row is returned when no other row dominates it; exact
/// duplicates of a non-dominated row are all returned (a row does not dominate its copy). To
/// minimise an objective, negate its column. Infinite values compare as usual.
///
/// ``O(n log n)`` for two objectives, ``O(n^2 d)`` otherwise; the GIL is released meanwhile.
///
/// Parameters
/// ----------
/// points : array_like of shape (n, d)
///     One row per point, one column per objective, real numbers; ``d >= 1``, ``n`` may be 0.
///
/// Returns
/// -------
/// numpy.ndarray of shape (k,), dtype int64
///     The indices of the non-dominated rows, ascending; ``points[indices]`` is the front.
///
/// Raises
/// ------
/// TypeError
///     If ``points`` does not hold real numbers.
/// ValueError
///     If ``points`` is not 2-D, has no column, or holds a NaN (NaN compares false with
///     everything, so a row holding one would be neither dominated nor dominating: filter such
///     rows first).
///
/// Examples
/// --------
/// >>> from pmcts.pareto import non_dominated
/// >>> non_dominated([[1.0, 5.0], [2.0, 2.0], [1.0, 1.0], [3.0, 1.0]]).tolist()
/// [0, 1, 3]
#[pyfunction]
#[pyo3(signature = (points))]
fn non_dominated<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let points = matrix(points, "points", "(n, d)", None)?;
    if let Some(row) = first_nan_row(&points.values, points.n_cols) {
        return Err(value_error(format!(
            "point {row} has a NaN coordinate; a NaN row is neither dominated nor dominating, \
             so filter such rows first"
        )));
    }
    let indices = py
        .detach(|| try_non_dominated(&points.values, points.n_cols))
        .into_py_result()?;
    Ok(indices_to_numpy(py, &indices))
}

/// Exact hypervolume dominated by ``points`` and bounded below by ``reference``, every
/// objective maximised.
///
/// The volume (length for one objective, area for two) of the region of points ``z`` with
/// ``reference <= z <= p`` for some row ``p``. Rows that do not strictly beat the reference in
/// every objective contribute nothing, so a reference above every point gives 0.0.
/// Implemented for 1, 2 (``O(n log n)``) and 3 objectives (``O(n^2 log n)``); the GIL is
/// released meanwhile.
///
/// Parameters
/// ----------
/// points : array_like of shape (n, d)
///     One row per point, one column per objective; ``d`` in 1, 2, 3; ``n`` may be 0.
/// reference : array_like of shape (d,)
///     The reference point, finite, typically worse than every point in every objective.
///
/// Returns
/// -------
/// float
///     The hypervolume.
///
/// Raises
/// ------
/// TypeError
///     If ``points`` or ``reference`` does not hold real numbers.
/// ValueError
///     If ``points`` is not 2-D, ``reference`` is not 1-D of length ``d``, ``d`` is not 1, 2 or
///     3, or a value is NaN or infinite.
///
/// Examples
/// --------
/// >>> from pmcts.pareto import hypervolume
/// >>> hypervolume([[2.0, 1.0], [1.0, 2.0]], [0.0, 0.0])
/// 3.0
#[pyfunction]
#[pyo3(signature = (points, reference))]
fn hypervolume(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    reference: &Bound<'_, PyAny>,
) -> PyResult<f64> {
    let points = matrix(points, "points", "(n, d)", None)?;
    // The length is checked by the Rust side, whose message names both numbers.
    let reference = vector(reference, "reference", "(d,)", None)?;
    py.detach(|| core_hypervolume(&points.values, points.n_cols, &reference))
        .into_py_result()
}
