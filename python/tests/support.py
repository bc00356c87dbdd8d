"""Test support: an independent NumPy GP posterior and the golden files of ``../shared``."""

import os
import pathlib

import numpy as np
import pytest

# ``<checkout>/python/tests`` -> ``<checkout>/../shared``.
SHARED_DIR = pathlib.Path(__file__).resolve().parents[3] / "shared"


def shared_path(relative):
    """Path of a file under ``../shared``; fails under ``CI=true`` when it is missing and
    skips (with the reason) otherwise, as the Rust tests do."""
    path = SHARED_DIR / relative
    if path.exists():
        return path
    message = f"{path} not found (the shared directory beside the checkout)"
    if os.environ.get("CI") == "true":
        pytest.fail(f"{message}; it must exist in CI")
    pytest.skip(f"notice: {message}; skipping the golden-file test")


def kernel_matrix(kind, signal_variance, length_scale, a, b):
    """``k(a_i, b_j)`` with pmcts_gp's parameterisation (scikit-learn's conventions)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    scales = np.broadcast_to(np.asarray(length_scale, dtype=float), (a.shape[1],))
    diff = (a[:, None, :] - b[None, :, :]) / scales
    r2 = np.sum(diff * diff, axis=-1)
    r = np.sqrt(r2)
    if kind == "rbf":
        c = np.exp(-0.5 * r2)
    elif kind == "matern12":
        c = np.exp(-r)
    elif kind == "matern32":
        c = (1.0 + np.sqrt(3.0) * r) * np.exp(-np.sqrt(3.0) * r)
    elif kind == "matern52":
        c = (1.0 + np.sqrt(5.0) * r + 5.0 * r2 / 3.0) * np.exp(-np.sqrt(5.0) * r)
    else:
        raise ValueError(kind)
    return signal_variance * c


def reference_posterior(
    kind, signal_variance, length_scale, noise_variance, x, y, x_test, normalize=False
):
    """The closed-form GP posterior: mean, latent variance, and the log marginal likelihood
    (of the standardised targets when ``normalize``), computed independently of pmcts."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    offset, scale = 0.0, 1.0
    if normalize and len(y):
        offset = y.mean()
        scale = y.std() or 1.0  # population std, as pmcts_gp standardises
    target = (y - offset) / scale
    gram = kernel_matrix(kind, signal_variance, length_scale, x, x)
    gram += noise_variance * np.eye(len(x))
    lower = np.linalg.cholesky(gram)
    alpha = np.linalg.solve(gram, target)
    cross = kernel_matrix(kind, signal_variance, length_scale, x, x_test)
    mean = offset + scale * cross.T @ alpha
    v = np.linalg.solve(lower, cross)
    variance = np.clip(signal_variance - np.sum(v * v, axis=0), 0.0, None) * scale**2
    lml = (
        -0.5 * target @ alpha
        - np.sum(np.log(np.diag(lower)))
        - 0.5 * len(x) * np.log(2.0 * np.pi)
    )
    return mean, variance, lml
