"""GaussianProcess against an independent NumPy posterior, and its own invariants."""

import numpy as np
import pytest

from pmcts import GaussianProcess, gp as gp_module
from support import reference_posterior

KERNELS = ["rbf", "matern12", "matern32", "matern52"]


@pytest.mark.parametrize("kind", KERNELS)
@pytest.mark.parametrize("length_scale", [1.3, [0.8, 2.0]], ids=["isotropic", "ard"])
def test_predictions_match_closed_form(dataset, kind, length_scale):
    x, y, x_test = dataset
    gp = GaussianProcess(kind, signal_variance=0.7, length_scale=length_scale,
                         noise_variance=0.02).fit(x, y)
    mean, variance, lml = reference_posterior(kind, 0.7, length_scale, 0.02, x, y, x_test)
    got_mean, got_std = gp.predict(x_test, return_std=True)
    np.testing.assert_allclose(got_mean, mean, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(got_std, np.sqrt(variance), rtol=1e-8, atol=1e-10)
    _, noisy_std = gp.predict(x_test, return_std=True, include_noise=True)
    np.testing.assert_allclose(noisy_std, np.sqrt(variance + 0.02), rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(gp.predict(x_test), mean, rtol=1e-8, atol=1e-10)
    assert gp.log_marginal_likelihood == pytest.approx(lml, rel=1e-10, abs=1e-8)
    assert gp.jitter == 0.0


def test_normalized_output_matches_closed_form(dataset):
    x, y, x_test = dataset
    y = 10.0 + 3.0 * y
    gp = GaussianProcess("matern52", 0.9, 1.1, 0.05, normalize_output=True).fit(x, y)
    mean, variance, lml = reference_posterior("matern52", 0.9, 1.1, 0.05, x, y, x_test,
                                              normalize=True)
    got_mean, got_std = gp.predict(x_test, return_std=True)
    np.testing.assert_allclose(got_mean, mean, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(got_std, np.sqrt(variance), rtol=1e-8, atol=1e-10)
    assert gp.log_marginal_likelihood == pytest.approx(lml, rel=1e-10, abs=1e-8)


def test_one_dimensional_inputs_and_prior():
    gp = GaussianProcess("rbf", 2.0, 0.5, 1e-3).fit(np.empty((0, 1)), np.empty(0))
    assert gp.n_samples == 0 and gp.input_dim == 1
    mean, std = gp.predict([[0.0], [3.0]], return_std=True)
    np.testing.assert_array_equal(mean, [0.0, 0.0])
    np.testing.assert_allclose(std, np.sqrt([2.0, 2.0]))
    x = np.linspace(0.0, 3.0, 7)[:, None]
    gp.fit(x, np.cos(x[:, 0]))
    expected, _, _ = reference_posterior("rbf", 2.0, 0.5, 1e-3, x, np.cos(x[:, 0]), x + 0.1)
    np.testing.assert_allclose(gp.predict(x + 0.1), expected, rtol=1e-8, atol=1e-10)


def test_accepts_lists_ints_and_non_contiguous_arrays(dataset):
    x, y, x_test = dataset
    reference = GaussianProcess().fit(x, y).predict(x_test)
    fortran = np.asfortranarray(x)
    strided = np.repeat(x_test, 2, axis=0)[::2]
    gp = GaussianProcess().fit(fortran, list(y))
    np.testing.assert_array_equal(gp.predict(strided), reference)
    np.testing.assert_array_equal(gp.predict(x_test.tolist()), reference)
    as_float32 = GaussianProcess().fit(x.astype(np.float32), y).predict(x_test)
    assert as_float32.dtype == np.float64 and as_float32.shape == (40,)
    ints = GaussianProcess().fit([[0, 0], [1, 2], [3, 1]], [1, 0, 2])
    assert ints.predict([[1, 1]]).shape == (1,)


@pytest.mark.parametrize("normalize", [False, True])
def test_add_samples_equals_refit(dataset, normalize):
    x, y, x_test = dataset
    grown = GaussianProcess("matern32", 0.8, [1.0, 1.5], 0.03, normalize_output=normalize)
    grown.fit(x[:12], y[:12])
    assert grown.add_samples(x[12:13], y[12:13]) is grown
    grown.add_samples(x[13:20], y[13:20]).add_samples(x[20:], y[20:])
    grown.add_samples(np.empty((0, 2)), np.empty(0))
    refit = GaussianProcess("matern32", 0.8, [1.0, 1.5], 0.03, normalize_output=normalize)
    refit.fit(x, y)
    assert grown.n_samples == refit.n_samples == 25
    for a, b in zip(grown.predict(x_test, return_std=True), refit.predict(x_test, return_std=True)):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)
    assert grown.log_marginal_likelihood == pytest.approx(refit.log_marginal_likelihood, rel=1e-10)


def test_fit_returns_self_and_replaces_the_model(dataset):
    x, y, _ = dataset
    gp = GaussianProcess()
    assert gp.n_samples == 0 and gp.input_dim is None and gp.log_marginal_likelihood is None
    assert gp.fit(x, y) is gp
    assert gp.n_samples == 25 and gp.input_dim == 2
    gp.fit(x[:5, :1], y[:5])
    assert gp.n_samples == 5 and gp.input_dim == 1


def test_hyperparameter_fit_is_deterministic_and_increases_the_likelihood(dataset):
    x, y, _ = dataset

    def fitted(seed):
        gp = GaussianProcess("rbf", 0.5, 3.0, 0.2).fit(x, y)
        before = gp.log_marginal_likelihood
        result = gp.fit_hyperparameters(restarts=2, seed=seed, max_iterations=60)
        return gp, before, result

    gp, before, result = fitted(11)
    again, _, result_again = fitted(11)
    assert result == result_again
    np.testing.assert_array_equal(gp.predict(x), again.predict(x))
    assert result["log_marginal_likelihood"] > before + 1.0
    assert result["n_starts"] == 3 and result["n_evaluations"] > 3
    assert gp.log_marginal_likelihood == result["log_marginal_likelihood"]
    assert gp.signal_variance == result["signal_variance"]
    assert gp.length_scale == result["length_scale"]
    assert gp.noise_variance == result["noise_variance"]
    # The fitted model is the fit at the reported hyperparameters.
    refit = GaussianProcess("rbf", result["signal_variance"], result["length_scale"],
                            result["noise_variance"]).fit(x, y)
    np.testing.assert_allclose(refit.predict(x), gp.predict(x), rtol=1e-10, atol=1e-12)
    # ...and the next fit keeps them.
    gp.fit(x[:10], y[:10])
    assert gp.signal_variance == result["signal_variance"]


def test_hyperparameter_fit_respects_bounds_and_ard(dataset):
    x, y, _ = dataset
    gp = GaussianProcess("matern52", 1.0, [1.0, 1.0], 0.1).fit(x, y)
    result = gp.fit_hyperparameters(
        restarts=1, seed=3, max_iterations=40,
        bounds={"length_scale": (0.5, 0.6), "noise_variance": (1e-3, 1e-2)},
    )
    assert isinstance(result["length_scale"], np.ndarray)
    assert result["length_scale"].shape == (2,)
    assert np.all((result["length_scale"] >= 0.5 - 1e-12) & (result["length_scale"] <= 0.6 + 1e-12))
    assert 1e-3 - 1e-15 <= result["noise_variance"] <= 1e-2 + 1e-15
    np.testing.assert_array_equal(gp.length_scale, result["length_scale"])


def test_properties_and_repr():
    gp = GaussianProcess("matern12", signal_variance=2.5, length_scale=np.array([1.0, 3.0]),
                         noise_variance=0.0, normalize_output=True)
    assert gp.kernel == "matern12"
    assert gp.signal_variance == 2.5
    np.testing.assert_array_equal(gp.length_scale, [1.0, 3.0])
    assert gp.noise_variance == 0.0
    assert gp.normalize_output is True
    assert gp.jitter is None
    assert repr(gp) == ("GaussianProcess(kernel='matern12', signal_variance=2.5, "
                        "length_scale=[1.0, 3.0], noise_variance=0.0, normalize_output=True)")
    assert isinstance(GaussianProcess(length_scale=np.float64(2.0)).length_scale, float)
    assert GaussianProcess(length_scale=np.array(2.0)).length_scale == 2.0
    assert GaussianProcess.__module__ == "pmcts.gp"
    assert gp_module.GaussianProcess is GaussianProcess


def test_duplicate_inputs_get_jitter_or_fit():
    # Zero noise and duplicate inputs: singular without jitter; the fit escalates it.
    x = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])
    gp = GaussianProcess(noise_variance=0.0).fit(x, [1.0, 1.0, 2.0])
    assert gp.jitter > 0.0
    assert np.all(np.isfinite(gp.predict(x)))
