"""The online planner (``pmcts_sim::online::OnlinePlanner``): samples in, "where next?" out.

- :class:`Planner`: one robot's Gaussian-process model and Monte Carlo tree search; call
  :meth:`Planner.plan` with the robot's pose, :meth:`Planner.observe` with the samples it took,
  and :meth:`Planner.estimate` for the current map.
- :class:`Plan`: what :meth:`Planner.plan` chose, with the root's Pareto set.
- :class:`RootChild`: one primitive the search tried from the root.

Grids are row-major with row 0 in the south (``y_min``) and column 0 in the west (``x_min``).
"""

from ._pmcts import planner as _native

Planner = _native.Planner
Plan = _native.Plan
RootChild = _native.RootChild

__all__ = ["Planner", "Plan", "RootChild"]
