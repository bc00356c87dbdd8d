"""Pareto Monte Carlo tree search for multi-objective informative planning.

Python bindings of the pmcts Rust crates, NumPy arrays in and out:

- :class:`Planner` (also :mod:`pmcts.planner`): the online planner of one robot, with its
  Gaussian-process model: ``plan`` from a pose, ``observe`` samples, ``estimate`` the map
  (``pmcts_sim::online::OnlinePlanner``); its decisions are :class:`Plan` objects.
- :func:`run_experiment` (also :mod:`pmcts.experiment`): run an experiment file, built in
  (``"synthetic"``, ``"real"``, ...) or your own, as ``cargo xtask experiment`` does.
- :class:`GaussianProcess` (also :mod:`pmcts.gp`): exact Gaussian-process regression with a
  growable Cholesky factor (``pmcts_gp::ExactGp``).
- :mod:`pmcts.pareto`: non-dominated rows and exact hypervolume, every objective maximised
  (``pmcts_core::pareto``).
- :class:`PmctsError`: the base class of failures that are not bad input (bad input raises
  ``ValueError`` or ``TypeError``); :class:`StuckError`, one of them, when no motion from the
  robot's pose stays on water.

Long calls release the GIL.
"""

from ._pmcts import PmctsError, StuckError, __version__
from . import experiment, gp, pareto, planner
from .experiment import run_experiment
from .gp import GaussianProcess
from .planner import Plan, Planner, RootChild

__all__ = [
    "GaussianProcess",
    "Plan",
    "Planner",
    "PmctsError",
    "RootChild",
    "StuckError",
    "experiment",
    "gp",
    "pareto",
    "planner",
    "run_experiment",
    "__version__",
]
