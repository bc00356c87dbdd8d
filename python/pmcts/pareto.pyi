import numpy as np
from numpy.typing import ArrayLike, NDArray

def non_dominated(points: ArrayLike) -> NDArray[np.int64]:
    """Ascending indices of the rows of ``points`` (n, d) that no other row dominates.

    Every objective is maximised: ``a`` dominates ``b`` when ``a >= b`` in every column and
    ``a > b`` in at least one. NaN raises ``ValueError``.
    """

def hypervolume(points: ArrayLike, reference: ArrayLike) -> float:
    """Exact hypervolume of ``points`` (n, d), d in 1..3, above ``reference`` (d,), maximising."""

__all__ = ["non_dominated", "hypervolume"]
