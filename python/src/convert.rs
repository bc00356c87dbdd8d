//! NumPy arrays in and out: the one place where Python values become Rust slices.
//!
//! Every binding reads its array arguments through [`matrix`] and [`vector`], which accept
//! anything `numpy.asarray` turns into a real-valued array (float, int or bool arrays, nested
//! lists, scalars where a vector of one is meant is *not* accepted), and reject
//!
//! - other dtypes (strings, objects, complex numbers) with `TypeError`,
//! - the wrong number of dimensions or the wrong length with `ValueError`, whose message names
//!   the argument, the expected shape and the shape it got.
//!
//! The values are **copied** into a `Vec<f64>` while the GIL is held, so the bindings can then
//! release the GIL (`Python::detach`) without another Python thread being able to change the
//! array under the Rust code. The copy is `O(n d)`, negligible beside the `O(n^2)`-`O(n^3)` work
//! that follows. Finiteness is left to the Rust crates, which check it and name the offending row
//! (see `errors`), except where a crate tolerates NaN by design ([`first_nan_row`]).

use numpy::{
    PyArray1, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::value_error;

/// A dense row-major matrix copied out of a 2-D NumPy array.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Matrix {
    /// `n_rows * n_cols` values, row after row.
    pub(crate) values: Vec<f64>,
    /// Number of rows (points, samples).
    pub(crate) n_rows: usize,
    /// Number of columns (input dimensions, objectives).
    pub(crate) n_cols: usize,
}

/// `(5,)`, `(3, 2)`, `()`: a shape as NumPy prints it.
pub(crate) fn format_shape(shape: &[usize]) -> String {
    match shape {
        [] => "()".to_string(),
        [only] => format!("({only},)"),
        _ => {
            let parts: Vec<String> = shape.iter().map(usize::to_string).collect();
            format!("({})", parts.join(", "))
        }
    }
}

/// `value` as a C-contiguous float64 NumPy array (no copy when it already is one).
///
/// `name` is the argument's name in error messages. Raises `TypeError` unless the values are
/// real numbers (NumPy dtype kinds bool, signed/unsigned int and float).
pub(crate) fn float_array<'py>(
    value: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let py = value.py();
    let numpy = py.import("numpy")?;
    let array = if value.is_instance_of::<PyUntypedArray>() {
        value.clone()
    } else {
        numpy
            .call_method1("asarray", (value,))
            .map_err(|error| value_error(format!("{name} is not a rectangular array: {error}")))?
    };
    let untyped = array.cast::<PyUntypedArray>()?;
    let dtype = untyped.dtype();
    if !matches!(dtype.kind(), b'b' | b'i' | b'u' | b'f') {
        return Err(PyTypeError::new_err(format!(
            "{name} must hold real numbers (a float, int or bool array), got an array of {}",
            dtype.repr()?
        )));
    }
    // `asarray(order="C")`, not `ascontiguousarray`, which turns a 0-d array into shape (1,).
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", numpy.getattr("float64")?)?;
    kwargs.set_item("order", "C")?;
    let contiguous = numpy.call_method("asarray", (array,), Some(&kwargs))?;
    Ok(contiguous.cast_into::<PyArrayDyn<f64>>()?)
}

/// Copies the values of a C-contiguous float64 array.
fn copy_values(array: &Bound<'_, PyArrayDyn<f64>>) -> PyResult<Vec<f64>> {
    Ok(array.readonly().as_slice()?.to_vec())
}

/// A 2-D real array of shape `(n, d)`, copied row-major.
///
/// `expected` describes the shape for the error message, for example `"(n, d)"` or `"(m, 2)"`;
/// `n_cols`, when given, is the required number of columns (with `expected` saying why).
pub(crate) fn matrix(
    value: &Bound<'_, PyAny>,
    name: &str,
    expected: &str,
    n_cols: Option<usize>,
) -> PyResult<Matrix> {
    let array = float_array(value, name)?;
    let shape = array.shape().to_vec();
    let [n_rows, found_cols] = shape[..] else {
        return Err(value_error(format!(
            "{name} must be a 2-D array of shape {expected}, got an array of shape {}",
            format_shape(&shape)
        )));
    };
    if let Some(required) = n_cols
        && found_cols != required
    {
        return Err(value_error(format!(
            "{name} must have shape {expected}, got an array of shape {}",
            format_shape(&shape)
        )));
    }
    Ok(Matrix {
        values: copy_values(&array)?,
        n_rows,
        n_cols: found_cols,
    })
}

/// A 1-D real array, copied; `len`, when given, is the required length (with `expected`, for
/// example `"(n,) with n = X.shape[0] = 5"`, saying why).
pub(crate) fn vector(
    value: &Bound<'_, PyAny>,
    name: &str,
    expected: &str,
    len: Option<usize>,
) -> PyResult<Vec<f64>> {
    let array = float_array(value, name)?;
    let shape = array.shape().to_vec();
    let shape_ok = match shape[..] {
        [found] => len.is_none_or(|required| required == found),
        _ => false,
    };
    if !shape_ok {
        return Err(value_error(format!(
            "{name} must be a 1-D array of shape {expected}, got an array of shape {}",
            format_shape(&shape)
        )));
    }
    copy_values(&array)
}

/// The first row of a row-major matrix that holds a NaN, if any.
pub(crate) fn first_nan_row(values: &[f64], n_cols: usize) -> Option<usize> {
    values
        .iter()
        .position(|v| v.is_nan())
        .map(|position| position / n_cols.max(1))
}

/// A 1-D float64 NumPy array that takes ownership of `values` (no copy).
pub(crate) fn to_numpy(py: Python<'_>, values: Vec<f64>) -> Bound<'_, PyArray1<f64>> {
    PyArray1::from_vec(py, values)
}

/// Indices as a 1-D int64 NumPy array (`numpy.intp` on 64-bit platforms), usable for indexing.
pub(crate) fn indices_to_numpy<'py>(
    py: Python<'py>,
    indices: &[usize],
) -> Bound<'py, PyArray1<i64>> {
    // An index of a Rust slice is below isize::MAX, so it fits in i64 on every platform.
    let indices: Vec<i64> = indices.iter().map(|&index| index as i64).collect();
    PyArray1::from_vec(py, indices)
}
