from typing import (
    Any,
    Dict,
    List,
    Literal,
    Mapping,
    Optional,
    Sequence,
    Tuple,
    Union,
    final,
    overload,
)

import os

import numpy as np
from numpy.typing import ArrayLike, NDArray

_PlannerKind = Literal[
    "pareto_mcts", "information_mcts", "ucb_mcts", "weighted_sum_mcts", "lawnmower"
]

@final
class RootChild:
    """One primitive the search tried from the root (read-only)."""

    @property
    def primitive(self) -> int:
        """The primitive's index in the robot's library."""
    @property
    def visits(self) -> int:
        """Search iterations through this child."""
    @property
    def mean_return(self) -> NDArray[np.float64]:
        """Mean return vector (raw): ``[variance reduction, hotspot value]`` for Pareto MCTS."""
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...

@final
class Plan:
    """What :meth:`Planner.plan` chose (read-only); array attributes are new on each access."""

    @property
    def primitive(self) -> Optional[int]:
        """The chosen primitive's index, or None for a sweep, a loiter and an escape."""
    @property
    def motion(self) -> str:
        """``"primitive"``, ``"sweep"``, ``"detour"``, ``"loiter"`` or ``"escape"``."""
    @property
    def waypoints(self) -> NDArray[np.float64]:
        """Sample poses along the path, shape (k, 3): ``x, y, theta``."""
    @property
    def path_end(self) -> Tuple[float, float, float]:
        """The pose ``(x, y, theta)`` at the end of the path."""
    @property
    def path_length(self) -> float:
        """Length of the path in metres."""
    @property
    def pareto_set(self) -> List[RootChild]:
        """The root's Pareto set among the tried primitives."""
    @property
    def root(self) -> List[RootChild]:
        """Every primitive the search tried from the root."""
    @property
    def iterations(self) -> int:
        """Search iterations run (0 for the lawnmower)."""
    @property
    def non_finite_returns(self) -> int:
        """Simulated trajectories whose return was not finite."""
    @property
    def model_update(self) -> str:
        """``"not_due"``, ``"applied"``, ``"deferred"``, ``"refit_failed"`` or ``"failed"``."""
    @property
    def model_update_error(self) -> Optional[str]:
        """Why the model update failed, else None."""
    @property
    def elapsed(self) -> float:
        """Wall time of the decision in seconds, measured by the Rust planner."""

@final
class Planner:
    """The online planner of one robot (``pmcts_sim::online::OnlinePlanner``).

    The robot's whole loop (observe, refit, plan), not one decision: each :meth:`plan` runs one
    decision of the planner kind given as ``planner``.

    Grids are row-major, row 0 in the south, column 0 in the west.

    Parameters
    ----------
    mission : dict, optional
        The ``[mission]`` keys of an experiment file, as nested dicts (None: the defaults).
    planner : str or dict, default "pareto_mcts"
        A planner kind, or a dict like a ``[[planners]]`` table.
    area : tuple of 4 floats, default (0.0, 10000.0, 0.0, 10000.0)
        The workspace ``(x_min, x_max, y_min, y_max)`` in metres.
    planning_shape : tuple of 2 ints, default (30, 30)
        ``(rows, cols)`` of the planning grid.
    mask : numpy.ndarray of bool, shape planning_shape, optional
        True where the robot may go, row 0 in the south.
    seed : int, default 0
        Seed of every random choice.
    """

    def __new__(
        cls,
        mission: Optional[Mapping[str, Any]] = None,
        planner: Union[_PlannerKind, str, Mapping[str, Any]] = "pareto_mcts",
        area: Sequence[float] = (0.0, 10000.0, 0.0, 10000.0),
        planning_shape: Sequence[int] = (30, 30),
        mask: Optional[ArrayLike] = None,
        seed: int = 0,
    ) -> "Planner": ...
    def observe(self, points: ArrayLike, values: ArrayLike) -> None:
        """Add samples: ``values`` (n,) measured at ``points`` (n, 2)."""
    def plan(
        self,
        pose: Sequence[float],
        iterations: Optional[int] = None,
        time_limit: Optional[float] = None,
    ) -> Plan:
        """Choose the primitive to drive from ``pose`` ``(x, y, theta)``.

        Raises ``ValueError`` for a pose outside the area or on a masked cell, and
        :class:`pmcts.StuckError` when no motion from it stays on water.
        """
    @overload
    def estimate(
        self, shape: Optional[Sequence[int]] = None, return_std: Literal[False] = False
    ) -> NDArray[np.float64]: ...
    @overload
    def estimate(
        self, shape: Optional[Sequence[int]], return_std: Literal[True]
    ) -> Tuple[NDArray[np.float64], NDArray[np.float64]]: ...
    @overload
    def estimate(
        self, shape: Optional[Sequence[int]] = None, *, return_std: Literal[True]
    ) -> Tuple[NDArray[np.float64], NDArray[np.float64]]: ...
    @overload
    def estimate(
        self, shape: Optional[Sequence[int]] = None, return_std: bool = False
    ) -> Union[NDArray[np.float64], Tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """The map (mean, and std with ``return_std``) on a (rows, cols) grid, row 0 south."""
    @overload
    def predict(
        self, points: ArrayLike, return_std: Literal[False] = False, include_noise: bool = False
    ) -> NDArray[np.float64]: ...
    @overload
    def predict(
        self, points: ArrayLike, return_std: Literal[True], include_noise: bool = False
    ) -> Tuple[NDArray[np.float64], NDArray[np.float64]]: ...
    @overload
    def predict(
        self, points: ArrayLike, return_std: bool = False, include_noise: bool = False
    ) -> Union[NDArray[np.float64], Tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """The model's mean (and std with ``return_std``) at ``points`` (n, 2)."""
    def update_model(self) -> str:
        """Refit the model now if a refit is due: ``"not_due"``, ``"applied"`` or
        ``"refit_failed"``."""
    def save(self, path: Union[str, "os.PathLike[str]"]) -> None:
        """Save the whole planner to ``path`` (checksummed, atomic)."""
    @staticmethod
    def load(path: Union[str, "os.PathLike[str]"]) -> "Planner":
        """The planner saved at ``path``; it plans bit for bit as the saved one."""
    def join_team(
        self,
        robot: int,
        plan_lifetime: int = 4,
        teammate_hotspots: Literal["kept", "discounted"] = "kept",
    ) -> None:
        """Make this planner robot ``robot`` of a team."""
    def announce(self, plan: Plan) -> Dict[str, Any]:
        """The message announcing ``plan``: ``{"robot", "decision", "points"}``."""
    def teammate_plan(self, robot: int, decision: int, points: ArrayLike) -> bool:
        """Hold a teammate's announced plan; False if it is stale."""
    def observe_teammate(
        self, robot: int, decision: int, points: ArrayLike, values: ArrayLike
    ) -> None:
        """Add a teammate's samples of its decision ``decision``."""
    def set_min_separation(self, separation: Optional[float]) -> None:
        """Keep motions ``separation`` metres from teammates' plans and positions (None: off)."""
    @property
    def robot(self) -> Optional[int]:
        """This robot's identity in its team, or None."""
    @property
    def n_own_samples(self) -> int:
        """Samples this robot took itself."""
    @property
    def teammate_plans(self) -> List[Tuple[int, int, NDArray[np.float64]]]:
        """The teammates' plans the next plan uses: ``(robot, decision, points)``."""
    @property
    def samples(self) -> NDArray[np.float64]:
        """Every sample so far, shape (n, 3): ``x, y, value``."""
    @property
    def n_samples(self) -> int:
        """Number of samples observed."""
    @property
    def n_decisions(self) -> int:
        """Number of decisions made."""
    @property
    def n_primitives(self) -> int:
        """Number of motion primitives of the robot."""
    @property
    def area(self) -> Tuple[float, float, float, float]:
        """The workspace ``(x_min, x_max, y_min, y_max)``."""
    @property
    def planning_shape(self) -> Tuple[int, int]:
        """``(rows, cols)`` of the planning grid."""
    @property
    def mission(self) -> Dict[str, Any]:
        """The mission settings in use, every default filled in."""
    @property
    def planner(self) -> Dict[str, Any]:
        """The planner settings in use, every default filled in."""

__all__ = ["Planner", "Plan", "RootChild"]
