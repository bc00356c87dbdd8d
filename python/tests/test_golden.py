"""GaussianProcess against scikit-learn's GaussianProcessRegressor (``shared/golden``)."""

import json

import numpy as np
import pytest

from pmcts import GaussianProcess
from support import shared_path

# scikit-learn adds ``alpha = 1e-10`` to the diagonal of the training covariance (not to the
# predictive noise), so the fit gets it as extra noise and the noise is added back to the
# latent variance by hand.
SKLEARN_ALPHA = 1e-10
KERNELS = {("rbf", None): "rbf", ("matern", 0.5): "matern12", ("matern", 1.5): "matern32",
           ("matern", 2.5): "matern52"}


def golden_cases():
    with open(shared_path("golden/gp_sklearn.json")) as file:
        return json.load(file)["cases"]


def fit_at(case, hyper):
    kind = KERNELS[(case["kernel"], case["nu"])]
    gp = GaussianProcess(kind, hyper["signal_variance"], hyper["length_scale"],
                         hyper["noise_variance"] + SKLEARN_ALPHA)
    return gp.fit(np.array(case["x"]), np.array(case["y"]))


def check_predictions(case, gp):
    noise = case["hyper"]["noise_variance"]
    mean, latent_std = gp.predict(np.array(case["x_test"]), return_std=True)
    np.testing.assert_allclose(mean, case["mean"], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(np.sqrt(latent_std**2 + noise), case["std"], rtol=1e-8)
    # The observation std includes the fit's noise, alpha included: 1e-10 more variance.
    _, observation_std = gp.predict(np.array(case["x_test"]), return_std=True,
                                    include_noise=True)
    np.testing.assert_allclose(observation_std, case["std"], rtol=1e-7)


def test_fixed_hyperparameters_match_scikit_learn():
    cases = [case for case in golden_cases() if not case["optimized"]]
    assert len(cases) == 3
    for case in cases:
        gp = fit_at(case, case["hyper"])
        assert gp.jitter == 0.0
        assert gp.log_marginal_likelihood == pytest.approx(case["log_marginal_likelihood"],
                                                           abs=1e-8)
        check_predictions(case, gp)


def test_optimized_hyperparameters_reach_scikit_learn_likelihood():
    (case,) = [case for case in golden_cases() if case["optimized"]]
    # The documented starting point: signal 0.8, length scale 1.7, noise 0.01.
    gp = GaussianProcess("rbf", 0.8, 1.7, 0.01).fit(np.array(case["x"]), np.array(case["y"]))
    result = gp.fit_hyperparameters(restarts=3, seed=0, max_iterations=200)
    assert result["log_marginal_likelihood"] >= case["log_marginal_likelihood"] - 1e-4
    assert result["n_starts"] == 4
    # scikit-learn's optimum reproduces its predictions.
    gp = fit_at(case, case["hyper"])
    assert gp.log_marginal_likelihood == pytest.approx(case["log_marginal_likelihood"], abs=1e-8)
    check_predictions(case, gp)
