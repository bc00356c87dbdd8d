from typing import Literal, Mapping, Optional, Tuple, TypedDict, Union, final, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

_KernelName = Literal["rbf", "matern12", "matern32", "matern52"]

class _HyperparameterFit(TypedDict):
    """What :meth:`GaussianProcess.fit_hyperparameters` returns (a plain dict at run time)."""

    signal_variance: float
    length_scale: Union[float, NDArray[np.float64]]
    noise_variance: float
    log_marginal_likelihood: float
    n_evaluations: int
    n_starts: int

@final
class GaussianProcess:
    """Exact Gaussian-process regression (``pmcts_gp::ExactGp``).

    The model is ``y = f(x) + e`` with ``f ~ GP(0, k)`` and ``e ~ N(0, noise_variance)``, where
    ``k(x, x') = signal_variance * c(r)`` and ``r = sqrt(sum_d ((x_d - x'_d) / l_d)^2)``;
    ``c`` is ``exp(-r^2 / 2)`` (rbf), ``exp(-r)`` (matern12),
    ``(1 + sqrt(3) r) exp(-sqrt(3) r)`` (matern32) or
    ``(1 + sqrt(5) r + 5 r^2 / 3) exp(-sqrt(5) r)`` (matern52).

    Parameters
    ----------
    kernel : {"rbf", "matern12", "matern32", "matern52"}, default "rbf"
        The kernel family.
    signal_variance : float, default 1.0
        The kernel's variance ``k(x, x)``; finite and > 0.
    length_scale : float or array_like of shape (d,), default 1.0
        Isotropic (a number) or ARD (one per input dimension); finite and > 0.
    noise_variance : float, default 1e-2
        Variance of the observation noise; finite and >= 0.
    normalize_output : bool, default False
        Standardise the targets before fitting (scikit-learn's ``normalize_y``).
    """

    def __new__(
        cls,
        kernel: _KernelName = "rbf",
        signal_variance: float = 1.0,
        length_scale: Union[float, ArrayLike] = 1.0,
        noise_variance: float = 0.01,
        normalize_output: bool = False,
    ) -> "GaussianProcess": ...
    def fit(self, X: ArrayLike, y: ArrayLike) -> "GaussianProcess":
        """Fit the model to ``X`` of shape (n, d) and ``y`` of shape (n,); returns ``self``."""
    @overload
    def predict(
        self, X: ArrayLike, return_std: Literal[False] = False, include_noise: bool = False
    ) -> NDArray[np.float64]: ...
    @overload
    def predict(
        self, X: ArrayLike, return_std: Literal[True], include_noise: bool = False
    ) -> Tuple[NDArray[np.float64], NDArray[np.float64]]: ...
    @overload
    def predict(
        self, X: ArrayLike, return_std: bool = False, include_noise: bool = False
    ) -> Union[NDArray[np.float64], Tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """Predictive mean of shape (m,), and the standard deviation when ``return_std``."""
    def add_samples(self, X: ArrayLike, y: ArrayLike) -> "GaussianProcess":
        """Add samples without refitting (growable Cholesky); returns ``self``."""
    def fit_hyperparameters(
        self,
        restarts: int = 2,
        seed: int = 0,
        max_iterations: int = 100,
        bounds: Optional[Mapping[str, Tuple[float, float]]] = None,
    ) -> _HyperparameterFit:
        """Maximise the log marginal likelihood (seeded multi-start L-BFGS in box bounds)."""
    @property
    def n_samples(self) -> int:
        """Number of training samples (0 before :meth:`fit`)."""
    @property
    def input_dim(self) -> Optional[int]:
        """Number of input dimensions of the training data, or None before :meth:`fit`."""
    @property
    def kernel(self) -> _KernelName:
        """The kernel family."""
    @property
    def signal_variance(self) -> float:
        """The kernel's signal variance."""
    @property
    def length_scale(self) -> Union[float, NDArray[np.float64]]:
        """The length scale: a float (isotropic) or an array of shape (d,) (ARD)."""
    @property
    def noise_variance(self) -> float:
        """The observation noise variance."""
    @property
    def normalize_output(self) -> bool:
        """Whether the targets are standardised before fitting."""
    @property
    def log_marginal_likelihood(self) -> Optional[float]:
        """Log marginal likelihood of the training targets, or None before :meth:`fit`."""
    @property
    def jitter(self) -> Optional[float]:
        """Jitter added beyond the noise by the last factorisation, or None before :meth:`fit`."""

__all__ = ["GaussianProcess"]
