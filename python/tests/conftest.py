"""Fixtures shared by the tests, and a check that the installed package is the one tested."""

import numpy as np
import pytest

# The package under test must be the installed one, with its compiled ``_pmcts``; the source
# directory ``python/pmcts`` alone cannot be imported (``python -m pytest`` run inside
# ``python/`` puts it first on ``sys.path``).
try:
    import pmcts  # noqa: F401
except ImportError as error:  # pragma: no cover - a set-up error, not a test failure
    raise ImportError(
        f"cannot import the compiled pmcts ({error}): install it with `pip install ./python` "
        "and run pytest from the repository root (`python -m pytest python/tests`)"
    ) from error


@pytest.fixture
def dataset():
    """25 noisy samples of a smooth 2-D field on [0, 5]^2, and 40 test points."""
    rng = np.random.default_rng(7)
    x = rng.uniform(0.0, 5.0, size=(25, 2))
    y = np.sin(x[:, 0]) * np.cos(0.7 * x[:, 1]) + 0.05 * rng.standard_normal(25)
    x_test = rng.uniform(-0.5, 5.5, size=(40, 2))
    return x, y, x_test
