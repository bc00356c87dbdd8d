from . import experiment as experiment
from . import gp as gp
from . import pareto as pareto
from . import planner as planner
from .experiment import run_experiment as run_experiment
from .gp import GaussianProcess as GaussianProcess
from .planner import Plan as Plan
from .planner import Planner as Planner
from .planner import RootChild as RootChild

__version__: str

class PmctsError(Exception):
    """Base class of the failures of pmcts that are not bad input.

    Bad input (wrong shapes, NaN, negative variances, unknown names) raises ``ValueError`` or
    ``TypeError`` instead. A ``PmctsError`` is raised, for example, when a kernel matrix stays
    non positive definite even with the largest jitter, or when a model is used before it was
    fitted. The message is the Rust error's text.
    """

class StuckError(PmctsError):
    """No motion from the robot's pose stays on water (or in the area).

    Raised by ``Planner.plan``; the planner never returns a motion that leaves water instead,
    and nothing changed, so the robot may be moved and ``plan`` called again.
    """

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
