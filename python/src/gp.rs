//! `pmcts.gp`: the `GaussianProcess` class, a thin owner of a `pmcts_gp::ExactGp`.
//!
//! The class keeps the current hyperparameters (kernel, noise, options) and, once fitted, the
//! exact GP. Every long call (fit, predict, add_samples, fit_hyperparameters) copies its arrays
//! while holding the GIL and then releases it (`Python::detach`), so other Python threads run
//! meanwhile. Concurrent `predict` calls on one model are fine (`ExactGp` is `Sync`); a call that
//! changes the model while another thread uses it raises pyo3's "Already borrowed"
//! `RuntimeError` instead of racing.

use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pmcts_gp::{
    ExactGp, FitOptions, GpError, HyperparameterSearch, Kernel, KernelKind, PredictiveVariance,
};
use pyo3::IntoPyObjectExt;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

use crate::convert::{Matrix, float_array, format_shape, matrix, to_numpy, vector};
use crate::errors::{IntoPyResult, pmcts_error, value_error};

/// Registers the items of `pmcts.gp` in `module`.
pub(crate) fn register(module: &Bound<'_, PyModule>) -> PyResult<()> {
    module.add_class::<GaussianProcess>()
}

/// The kernel names the class accepts, with the Rust kind of each.
const KERNELS: [(&str, KernelKind); 4] = [
    ("rbf", KernelKind::Rbf),
    ("matern12", KernelKind::Matern12),
    ("matern32", KernelKind::Matern32),
    ("matern52", KernelKind::Matern52),
];

fn kernel_kind(name: &str) -> PyResult<KernelKind> {
    KERNELS
        .iter()
        .find(|(known, _)| *known == name)
        .map(|&(_, kind)| kind)
        .ok_or_else(|| {
            value_error(format!(
                "unknown kernel '{name}': expected one of 'rbf', 'matern12', 'matern32', 'matern52'"
            ))
        })
}

fn kernel_name(kind: KernelKind) -> &'static str {
    KERNELS
        .iter()
        .find(|(_, known)| *known == kind)
        .map_or("unknown", |&(name, _)| name)
}

/// `length_scale` as given: a number (isotropic) or a 1-D array (ARD, one per dimension).
fn length_scales(value: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let array = float_array(value, "length_scale")?;
    if array.ndim() > 1 || array.len() == 0 {
        return Err(value_error(format!(
            "length_scale must be a number or a non-empty 1-D array of shape (d,), got an \
             array of shape {}",
            format_shape(array.shape())
        )));
    }
    // A 0-d array holds one value: the isotropic case.
    Ok(array.readonly().as_slice()?.to_vec())
}

/// Rejects a signal plus noise variance that overflows to infinity.
///
/// pmcts_gp scales its jitter by this sum; when it is infinite the jitter escalation never
/// reaches its limit and the fit does not return, so the binding refuses such values.
fn check_diagonal_scale(signal_variance: f64, noise_variance: f64) -> PyResult<()> {
    if (signal_variance + noise_variance).is_finite() {
        Ok(())
    } else {
        Err(value_error(format!(
            "signal_variance + noise_variance = {signal_variance:e} + {noise_variance:e} \
             overflows to infinity; rescale the targets"
        )))
    }
}

/// The largest hyperparameter bound accepted: far beyond any useful value, and small enough that
/// sums of variances (the jitter's scale) cannot overflow.
const MAX_BOUND: f64 = 1e150;

/// `bounds` of `fit_hyperparameters`: a dict of `(lower, upper)` pairs in natural units.
fn search_bounds(
    bounds: Option<&Bound<'_, PyDict>>,
    search: &mut HyperparameterSearch,
) -> PyResult<()> {
    let Some(bounds) = bounds else {
        return Ok(());
    };
    for (key, value) in bounds.iter() {
        let key: String = key.extract()?;
        let target = match key.as_str() {
            "signal_variance" => &mut search.signal_variance_bounds,
            "length_scale" => &mut search.length_scale_bounds,
            "noise_variance" => &mut search.noise_variance_bounds,
            _ => {
                return Err(value_error(format!(
                    "unknown bound '{key}': expected 'signal_variance', 'length_scale' or \
                     'noise_variance'"
                )));
            }
        };
        let (lower, upper): (f64, f64) = value.extract().map_err(|_| {
            value_error(format!(
                "bounds['{key}'] must be a pair (lower, upper) of numbers, got {value}"
            ))
        })?;
        let valid = |v: f64| v.is_finite() && v > 0.0 && v <= MAX_BOUND;
        if !(valid(lower) && valid(upper) && lower <= upper) {
            return Err(value_error(format!(
                "bounds['{key}'] = ({lower}, {upper}): both bounds must be finite, > 0 and \
                 <= 1e150, and lower <= upper"
            )));
        }
        *target = (lower, upper);
    }
    Ok(())
}

/// Exact Gaussian-process regression (``pmcts_gp::ExactGp``).
///
/// The model is ``y = f(x) + e`` with ``f ~ GP(0, k)`` and ``e ~ N(0, noise_variance)``, where
/// ``k(x, x') = signal_variance * c(r)`` and ``r`` is the scaled distance
/// ``sqrt(sum_d ((x_d - x'_d) / l_d)^2)``. The correlation ``c`` is
///
/// - ``"rbf"``: ``exp(-r^2 / 2)``;
/// - ``"matern12"``: ``exp(-r)``;
/// - ``"matern32"``: ``(1 + sqrt(3) r) exp(-sqrt(3) r)``;
/// - ``"matern52"``: ``(1 + sqrt(5) r + 5 r^2 / 3) exp(-sqrt(5) r)``
///
/// (scikit-learn's ``RBF`` and ``Matern`` conventions). The Cholesky factor of the noisy kernel
/// matrix grows with :meth:`add_samples`, so new samples cost ``O(n^2 k)`` instead of a refit.
///
/// Long calls release the GIL. Several threads may call :meth:`predict` on one model at once;
/// calling :meth:`fit`, :meth:`add_samples` or :meth:`fit_hyperparameters` while another thread
/// uses the model raises ``RuntimeError``.
///
/// Parameters
/// ----------
/// kernel : {"rbf", "matern12", "matern32", "matern52"}, default "rbf"
///     The kernel family.
/// signal_variance : float, default 1.0
///     The kernel's variance ``k(x, x)``; finite and > 0.
/// length_scale : float or array_like of shape (d,), default 1.0
///     One length scale for every input dimension (isotropic), or one per input dimension
///     (ARD; a 1-D array of length 1 is isotropic too). Finite and > 0.
/// noise_variance : float, default 1e-2
///     Variance of the observation noise; finite and >= 0.
/// normalize_output : bool, default False
///     Standardise the targets (subtract their mean, divide by their standard deviation)
///     before fitting and undo it in predictions, like scikit-learn's ``normalize_y``. The
///     hyperparameters then refer to the standardised targets.
///
/// Raises
/// ------
/// ValueError
///     For an unknown kernel name, a hyperparameter that is not finite and positive (the noise
///     variance may be 0), or a signal plus noise variance that overflows.
/// TypeError
///     If ``length_scale`` is not made of real numbers.
///
/// Examples
/// --------
/// >>> import numpy as np
/// >>> from pmcts import GaussianProcess
/// >>> X = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
/// >>> gp = GaussianProcess("rbf", length_scale=0.5, noise_variance=1e-4).fit(X, [0.0, 1.0, 1.0])
/// >>> mean, std = gp.predict([[1.0, 0.0]], return_std=True)
/// >>> bool(abs(mean[0] - 1.0) < 1e-2 and std[0] < 1e-1)
/// True
#[pyclass(module = "pmcts.gp", name = "GaussianProcess")]
#[derive(Debug)]
pub(crate) struct GaussianProcess {
    /// The current kernel (updated by `fit_hyperparameters`; used by the next `fit`).
    kernel: Kernel,
    /// The current noise variance.
    noise_variance: f64,
    /// Fit options (target standardisation, jitter).
    options: FitOptions,
    /// The fitted model, `None` until `fit`.
    model: Option<ExactGp>,
}

impl GaussianProcess {
    fn model(&self) -> PyResult<&ExactGp> {
        self.model.as_ref().ok_or_else(not_fitted)
    }

    fn model_mut(&mut self) -> PyResult<&mut ExactGp> {
        self.model.as_mut().ok_or_else(not_fitted)
    }

    /// Test or training inputs of the fitted model's dimension `dim`.
    fn inputs(value: &Bound<'_, PyAny>, dim: usize) -> PyResult<Matrix> {
        let expected = format!("(m, {dim}) (the model was fitted on {dim} input dimensions)");
        matrix(value, "X", &expected, Some(dim))
    }

    /// Targets, one per row of `X`.
    fn targets(value: &Bound<'_, PyAny>, n_rows: usize) -> PyResult<Vec<f64>> {
        let expected = format!("(n,) with n = X.shape[0] = {n_rows}");
        vector(value, "y", &expected, Some(n_rows))
    }

    /// Checks that the kernel accepts `dim` input dimensions, with a message for Python users.
    fn check_dim(&self, dim: usize) -> PyResult<()> {
        if dim == 0 {
            return Err(value_error(
                "X must have at least one column (input dimension), got shape (n, 0)",
            ));
        }
        let n_scales = self.kernel.length_scales().len();
        if n_scales != 1 && n_scales != dim {
            return Err(value_error(format!(
                "X has {dim} columns but length_scale has {n_scales} entries: an ARD kernel \
                 needs one length scale per input dimension"
            )));
        }
        Ok(())
    }
}

/// A count given as a Python int: `ValueError` (not `OverflowError`) when negative.
fn non_negative(name: &str, value: i64) -> PyResult<usize> {
    usize::try_from(value).map_err(|_| value_error(format!("{name} must be >= 0, got {value}")))
}

fn not_fitted() -> PyErr {
    pmcts_error("this GaussianProcess is not fitted yet: call fit(X, y) first")
}

/// A length-scale vector as Python sees it: a float when isotropic, else an array.
fn length_scale_object<'py>(py: Python<'py>, kernel: &Kernel) -> PyResult<Bound<'py, PyAny>> {
    if kernel.is_isotropic() {
        kernel.length_scales()[0].into_bound_py_any(py)
    } else {
        Ok(PyArray1::from_slice(py, kernel.length_scales()).into_any())
    }
}

#[pymethods]
impl GaussianProcess {
    #[new]
    #[pyo3(
        signature = (kernel = "rbf", signal_variance = 1.0, length_scale = None, noise_variance = 1e-2, normalize_output = false),
        text_signature = "(kernel='rbf', signal_variance=1.0, length_scale=1.0, noise_variance=0.01, normalize_output=False)"
    )]
    fn new(
        kernel: &str,
        signal_variance: f64,
        length_scale: Option<&Bound<'_, PyAny>>,
        noise_variance: f64,
        normalize_output: bool,
    ) -> PyResult<Self> {
        let kind = kernel_kind(kernel)?;
        let scales = match length_scale {
            Some(value) => length_scales(value)?,
            None => vec![1.0],
        };
        let kernel = Kernel::ard(kind, signal_variance, &scales).into_py_result()?;
        let options = FitOptions {
            normalize_output,
            ..FitOptions::default()
        };
        // Validates the noise variance (and everything else) now rather than at the first fit.
        ExactGp::prior(kernel.clone(), noise_variance, scales.len(), options).into_py_result()?;
        check_diagonal_scale(signal_variance, noise_variance)?;
        Ok(GaussianProcess {
            kernel,
            noise_variance,
            options,
            model: None,
        })
    }

    /// Fit the model to training data with the current hyperparameters.
    ///
    /// Replaces any earlier fit. The hyperparameters are kept as they are (those given to the
    /// constructor, or the result of the last :meth:`fit_hyperparameters`).
    ///
    /// Parameters
    /// ----------
    /// X : array_like of shape (n, d)
    ///     Training inputs, one row per sample; real numbers (converted to float64). ``n`` may
    ///     be 0, which gives the prior.
    /// y : array_like of shape (n,)
    ///     Training targets.
    ///
    /// Returns
    /// -------
    /// GaussianProcess
    ///     ``self``, fitted.
    ///
    /// Raises
    /// ------
    /// TypeError
    ///     If ``X`` or ``y`` does not hold real numbers (strings, objects, complex numbers).
    /// ValueError
    ///     For a wrong shape, a NaN or infinite value, or ``d`` not matching an ARD
    ///     ``length_scale``.
    /// PmctsError
    ///     If the kernel matrix is not positive definite even with the largest jitter.
    #[allow(non_snake_case)]
    #[pyo3(signature = (X, y))]
    fn fit<'py>(
        mut slf: PyRefMut<'py, Self>,
        X: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
    ) -> PyResult<PyRefMut<'py, Self>> {
        let x = matrix(X, "X", "(n, d)", None)?;
        slf.check_dim(x.n_cols)?;
        let y = Self::targets(y, x.n_rows)?;
        let (kernel, noise, options) = (slf.kernel.clone(), slf.noise_variance, slf.options);
        let model = slf
            .py()
            .detach(move || ExactGp::fit(kernel, noise, &x.values, x.n_cols, &y, options))
            .into_py_result()?;
        slf.model = Some(model);
        Ok(slf)
    }

    /// Predictive mean, and optionally standard deviation, at test points.
    ///
    /// Parameters
    /// ----------
    /// X : array_like of shape (m, d)
    ///     Test inputs, with the ``d`` of the training inputs.
    /// return_std : bool, default False
    ///     Also return the predictive standard deviation.
    /// include_noise : bool, default False
    ///     With ``return_std``: the standard deviation of a new noisy observation
    ///     ``y = f(x) + e`` (latent variance plus ``noise_variance``, what scikit-learn's
    ///     ``GaussianProcessRegressor`` with a ``WhiteKernel`` reports) instead of that of the
    ///     latent function ``f(x)``. Ignored without ``return_std``.
    ///
    /// Returns
    /// -------
    /// mean : numpy.ndarray of shape (m,)
    ///     The predictive mean, in the units of the targets.
    /// std : numpy.ndarray of shape (m,)
    ///     The predictive standard deviation; returned only when ``return_std`` is true.
    ///
    /// Raises
    /// ------
    /// PmctsError
    ///     If the model is not fitted.
    /// TypeError, ValueError
    ///     For a wrong dtype, a wrong shape or a NaN or infinite value in ``X``.
    #[allow(non_snake_case)]
    #[pyo3(signature = (X, return_std = false, include_noise = false))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        X: &Bound<'py, PyAny>,
        return_std: bool,
        include_noise: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let model = self.model()?;
        let x = Self::inputs(X, model.dim())?;
        let variance_kind = if include_noise {
            PredictiveVariance::Observation
        } else {
            PredictiveVariance::Latent
        };
        let (mean, std) = py
            .detach(|| -> Result<_, GpError> {
                let mut mean = vec![0.0; x.n_rows];
                if !return_std {
                    model.predict_mean(&x.values, &mut mean)?;
                    return Ok((mean, None));
                }
                let mut variance = vec![0.0; x.n_rows];
                model.predict(&x.values, &mut mean, &mut variance, variance_kind)?;
                for v in &mut variance {
                    *v = v.sqrt();
                }
                Ok((mean, Some(variance)))
            })
            .into_py_result()?;
        let mean = to_numpy(py, mean);
        match std {
            Some(std) => (mean, to_numpy(py, std)).into_bound_py_any(py),
            None => Ok(mean.into_any()),
        }
    }

    /// Add training samples without refitting (the growable-Cholesky update).
    ///
    /// Gives the same model as :meth:`fit` on all the samples (to rounding) in
    /// ``O(n^2 k + k^3)`` for ``k`` new samples instead of ``O((n + k)^3)``. The
    /// hyperparameters are unchanged. On error the model is unchanged.
    ///
    /// Parameters
    /// ----------
    /// X : array_like of shape (k, d)
    ///     New inputs, with the ``d`` of the training inputs.
    /// y : array_like of shape (k,)
    ///     New targets.
    ///
    /// Returns
    /// -------
    /// GaussianProcess
    ///     ``self``, updated.
    ///
    /// Raises
    /// ------
    /// PmctsError
    ///     If the model is not fitted, or the extended kernel matrix is not positive definite
    ///     even with the largest jitter.
    /// TypeError, ValueError
    ///     For a wrong dtype, a wrong shape or a NaN or infinite value.
    #[allow(non_snake_case)]
    #[pyo3(signature = (X, y))]
    fn add_samples<'py>(
        mut slf: PyRefMut<'py, Self>,
        X: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
    ) -> PyResult<PyRefMut<'py, Self>> {
        let py = slf.py();
        let model = slf.model_mut()?;
        let x = Self::inputs(X, model.dim())?;
        let y = Self::targets(y, x.n_rows)?;
        py.detach(|| model.add_samples(&x.values, &y))
            .into_py_result()?;
        Ok(slf)
    }

    /// Fit the hyperparameters by maximising the log marginal likelihood.
    ///
    /// Projected L-BFGS in log space within box bounds, started from the current
    /// hyperparameters and from ``restarts`` further log-uniform random points drawn from a
    /// ChaCha8 generator seeded with ``seed``; the best result is kept and the model refitted
    /// with it. The same data, starting hyperparameters and seed give the same result.
    ///
    /// Parameters
    /// ----------
    /// restarts : int, default 2
    ///     Random starts in addition to the current hyperparameters.
    /// seed : int, default 0
    ///     Seed of the random starts (a non-negative integer below 2**64).
    /// max_iterations : int, default 100
    ///     L-BFGS iterations per start; at least 1.
    /// bounds : dict, optional
    ///     ``(lower, upper)`` bounds in natural units for any of the keys
    ///     ``"signal_variance"``, ``"length_scale"`` (every length scale) and
    ///     ``"noise_variance"``; each defaults to ``(1e-5, 1e5)``, as in scikit-learn, and must
    ///     lie in ``(0, 1e150]``.
    ///
    /// Returns
    /// -------
    /// dict
    ///     ``signal_variance`` (float), ``length_scale`` (float, or an array for an ARD
    ///     kernel), ``noise_variance`` (float), ``log_marginal_likelihood`` (float, of the
    ///     standardised targets when ``normalize_output`` is set), ``n_evaluations`` (int)
    ///     and ``n_starts`` (int).
    ///
    /// Raises
    /// ------
    /// PmctsError
    ///     If the model is not fitted.
    /// ValueError
    ///     For an unknown or invalid bound, or ``max_iterations`` of 0.
    #[pyo3(signature = (restarts = 2, seed = 0, max_iterations = 100, bounds = None))]
    fn fit_hyperparameters<'py>(
        &mut self,
        py: Python<'py>,
        restarts: i64,
        seed: i128,
        max_iterations: i64,
        bounds: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let seed = u64::try_from(seed)
            .map_err(|_| value_error(format!("seed must be in [0, 2**64), got {seed}")))?;
        let mut search = HyperparameterSearch {
            restarts: non_negative("restarts", restarts)?,
            max_iterations: non_negative("max_iterations", max_iterations)?,
            ..HyperparameterSearch::default()
        };
        search_bounds(bounds, &mut search)?;
        let model = self.model_mut()?;
        let report = py
            .detach(|| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                model.fit_hyperparameters(&mut rng, &search)
            })
            .into_py_result()?;
        let kernel = model.kernel().clone();
        let noise_variance = model.noise_variance();
        let result = PyDict::new(py);
        result.set_item("signal_variance", kernel.signal_variance())?;
        result.set_item("length_scale", length_scale_object(py, &kernel)?)?;
        result.set_item("noise_variance", noise_variance)?;
        result.set_item("log_marginal_likelihood", report.log_marginal_likelihood)?;
        result.set_item("n_evaluations", report.n_evaluations)?;
        result.set_item("n_starts", report.n_starts)?;
        self.kernel = kernel;
        self.noise_variance = noise_variance;
        Ok(result)
    }

    /// Number of training samples (0 before :meth:`fit`).
    #[getter]
    fn n_samples(&self) -> usize {
        self.model.as_ref().map_or(0, ExactGp::n_samples)
    }

    /// Number of input dimensions ``d`` of the training data, or None before :meth:`fit`.
    #[getter]
    fn input_dim(&self) -> Option<usize> {
        self.model.as_ref().map(ExactGp::dim)
    }

    /// The kernel family: ``"rbf"``, ``"matern12"``, ``"matern32"`` or ``"matern52"``.
    #[getter]
    fn kernel(&self) -> &'static str {
        kernel_name(self.kernel.kind())
    }

    /// The kernel's signal variance ``k(x, x)``.
    #[getter]
    fn signal_variance(&self) -> f64 {
        self.kernel.signal_variance()
    }

    /// The length scale: a float (isotropic) or a float64 array of shape (d,) (ARD).
    #[getter]
    fn length_scale<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        length_scale_object(py, &self.kernel)
    }

    /// The observation noise variance.
    #[getter]
    fn noise_variance(&self) -> f64 {
        self.noise_variance
    }

    /// Whether the targets are standardised before fitting.
    #[getter]
    fn normalize_output(&self) -> bool {
        self.options.normalize_output
    }

    /// Log marginal likelihood of the (standardised) training targets, or None before
    /// :meth:`fit`.
    #[getter]
    fn log_marginal_likelihood(&self) -> Option<f64> {
        self.model.as_ref().map(ExactGp::log_marginal_likelihood)
    }

    /// Jitter added to the kernel matrix's diagonal beyond the noise by the last
    /// factorisation (0.0 when none was needed), or None before :meth:`fit`.
    #[getter]
    fn jitter(&self) -> Option<f64> {
        self.model.as_ref().map(ExactGp::jitter)
    }

    fn __repr__(&self) -> String {
        let scales = self.kernel.length_scales();
        let length_scale = if self.kernel.is_isotropic() {
            format!("{:?}", scales[0])
        } else {
            format!("{scales:?}")
        };
        format!(
            "GaussianProcess(kernel='{}', signal_variance={:?}, length_scale={length_scale}, \
             noise_variance={:?}, normalize_output={})",
            self.kernel(),
            self.kernel.signal_variance(),
            self.noise_variance,
            if self.options.normalize_output {
                "True"
            } else {
                "False"
            },
        )
    }
}
