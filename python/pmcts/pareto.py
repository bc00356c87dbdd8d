"""Pareto utilities (``pmcts_core::pareto``), every objective **maximised**.

Row ``a`` of a points array dominates row ``b`` when ``a >= b`` in every column and ``a > b``
in at least one. To minimise an objective, negate its column.

- :func:`non_dominated`: the indices of the rows no other row dominates.
- :func:`hypervolume`: the exact volume dominated by the rows above a reference point, for one,
  two or three objectives.
"""

from ._pmcts import pareto as _native

non_dominated = _native.non_dominated
hypervolume = _native.hypervolume

__all__ = ["non_dominated", "hypervolume"]
