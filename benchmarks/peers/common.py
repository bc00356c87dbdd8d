"""The common protocol of the peer comparison (protocol.toml), shared by every harness.

NumPy only, so that the pmcts, PyPolo and SGP-Tools harnesses read the maps, sense, lay the
pilot and score with the same code. Definitions follow PyPolo 0.0.3 (see protocols.md §1):

- the map is laid over ``map_extent`` and read at the nearest cell (``GridMap.get``);
- the pilot is the degree-17 Bezier curve of ``pypolo.strategies.Bezier`` at 50 parameters;
- the evaluation grid is ``linspace(-10, 10, 50)`` squared, noise-free truth;
- RMSE, MAE, SMSE (MSE / Var(truth)), NLPD and MSLL of ``pypolo.experiments.Evaluator``.

Every harness writes one JSON file per run (:func:`write_run`) with the same layout, read by
``report.py``.
"""

from __future__ import annotations

import json
import math
import os
import platform
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

# One thread for the BLAS, OpenMP, TensorFlow and rayon pools (protocol.toml: timing on one
# core). Set at import, before NumPy is loaded, because the pools read these when they load:
# every harness imports this module before NumPy, torch, TensorFlow or pmcts.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                    "TF_NUM_INTRAOP_THREADS", "TF_NUM_INTEROP_THREADS", "RAYON_NUM_THREADS")
for _var in THREAD_VARIABLES:
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
LOG2PI = math.log(2.0 * math.pi)


def load_protocol(path: Optional[Path] = None) -> Dict[str, Any]:
    """protocol.toml as a dict."""
    with open(path or HERE / "protocol.toml", "rb") as f:
        return tomllib.load(f)


def map_path(protocol: Dict[str, Any], name: str) -> Path:
    """The .npy file of map ``name``; relative paths are taken from the project root."""
    p = Path(protocol["common"]["map_files"][name])
    path = p if p.is_absolute() else ROOT / p
    if not path.exists():
        raise FileNotFoundError(
            f"map {name}: {path} is missing (../shared/data holds three maps; N47W124 comes "
            "with the fetched attentive_kernels copy, see benchmarks/peers/INSTALL.md)"
        )
    return path


class Terrain:
    """A map laid over ``extent`` and read at the nearest cell, as PyPolo 0.0.3's GridMap."""

    def __init__(self, matrix: np.ndarray, extent: Sequence[float]):
        matrix = np.asarray(matrix, dtype=np.float64)
        if matrix.ndim != 2:
            raise ValueError(f"a map must be a 2-D array, got shape {matrix.shape}")
        self.matrix = matrix
        self.extent = [float(v) for v in extent]
        rows, cols = matrix.shape
        eps = 1e-4
        self.x_cell = (self.extent[1] - self.extent[0]) / cols + eps
        self.y_cell = (self.extent[3] - self.extent[2]) / rows + eps

    @classmethod
    def load(cls, protocol: Dict[str, Any], name: str) -> "Terrain":
        return cls(np.load(map_path(protocol, name)), protocol["common"]["map_extent"])

    def cells(self, points: np.ndarray) -> np.ndarray:
        """(rows, cols) of ``points`` (n, 2); raises when a point falls off the map."""
        pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
        cols = ((pts[:, 0] - self.extent[0]) / self.x_cell).astype(int)
        rows = ((pts[:, 1] - self.extent[2]) / self.y_cell).astype(int)
        nr, nc = self.matrix.shape
        bad = (rows < 0) | (rows >= nr) | (cols < 0) | (cols >= nc)
        if bad.any():
            raise ValueError(f"point {pts[np.argmax(bad)]} lies outside the map {self.extent}")
        return np.stack([rows, cols], axis=1)

    def truth(self, points: np.ndarray) -> np.ndarray:
        """Noise-free values at ``points`` (n, 2)."""
        rc = self.cells(points)
        return self.matrix[rc[:, 0], rc[:, 1]]

    def sense(self, points: np.ndarray, rng: np.random.RandomState, noise_std: float) -> np.ndarray:
        """Noisy readings at ``points``: the truth plus N(0, noise_std^2), drawn from ``rng``."""
        return rng.normal(loc=self.truth(points), scale=noise_std)


def bezier_pilot(task_extent: Sequence[float], n: int = 50) -> np.ndarray:
    """The AK pilot: PyPolo 0.0.3's degree-17 Bezier curve at ``linspace(0, 1, n)`` (n, 2)."""
    xmin, xmax, ymin, ymax = [float(v) for v in task_extent]
    xh, xq, x3 = (xmax - xmin) / 2 + xmin, (xmax - xmin) / 4 + xmin, 3 * (xmax - xmin) / 4 + xmin
    yh, yq, y3 = (ymax - ymin) / 2 + ymin, (ymax - ymin) / 4 + ymin, 3 * (ymax - ymin) / 4 + ymin
    ctrl = np.array([
        [xq, ymin], [xmin, ymin], [xmin, yq], [xmin, yh], [xmin, y3], [xmin, ymax],
        [xq, ymax], [xh, ymax], [x3, ymax], [xmax, ymax], [xmax, y3], [xmax, yh],
        [xmax, yq], [xmax, ymin], [x3, ymin], [xh, ymin], [xh, yq], [xh, yh],
    ])
    degree = len(ctrl) - 1
    t = np.linspace(0.0, 1.0, n)
    basis = np.stack(
        [math.comb(degree, i) * t**i * (1.0 - t) ** (degree - i) for i in range(degree + 1)],
        axis=1,
    )
    return basis @ ctrl


def evaluation_grid(protocol: Dict[str, Any]) -> np.ndarray:
    """The AK evaluation points (2500, 2): ``meshgrid`` of ``linspace`` over the task extent."""
    xmin, xmax, ymin, ymax = protocol["common"]["task_extent"]
    nx, ny = protocol["common"]["evaluation"]["grid"]
    xx, yy = np.meshgrid(np.linspace(xmin, xmax, nx), np.linspace(ymin, ymax, ny))
    return np.column_stack((xx.ravel(), yy.ravel()))


def metrics(mean: np.ndarray, std: np.ndarray, truth: np.ndarray, y_train: np.ndarray) -> Dict[str, float]:
    """PyPolo 0.0.3's Evaluator metrics; ``std`` is the predictive std of a noisy reading."""
    mean, std, truth = (np.asarray(a, dtype=np.float64).ravel() for a in (mean, std, truth))
    y_train = np.asarray(y_train, dtype=np.float64).ravel()
    if not (mean.shape == std.shape == truth.shape):
        raise ValueError("mean, std and truth must have the same length")
    if np.any(~np.isfinite(mean)) or np.any(~(std > 0)):
        raise ValueError("non-finite mean or non-positive std")
    err = np.abs(mean - truth)

    def log_loss(e: np.ndarray, s: Any) -> np.ndarray:
        return 0.5 * LOG2PI + np.log(s) + 0.5 * np.square(e / s)

    return {
        "rmse": float(np.sqrt(np.mean(err**2))),
        "mae": float(np.mean(err)),
        "smse": float(np.mean(err**2) / truth.var()),
        "nlpd": float(np.mean(log_loss(err, std))),
        "msll": float(np.mean(log_loss(err, std) - log_loss(truth - y_train.mean(), y_train.std()))),
    }


def arc_length(points: np.ndarray) -> float:
    """Length of the polyline through ``points`` (n, 2)."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


@dataclass
class Run:
    """One mission of one method on one map and seed, in the common layout."""

    peer: str  # "pmcts", "pypolo", "sgptools"
    method: str  # e.g. "pareto_mcts", "myopic-ak", "ContinuousSGP"
    map: str
    seed: int
    protocol: str  # "common" or "published"
    curve: List[Dict[str, float]] = field(default_factory=list)  # rows: samples, distance, metrics
    decision_seconds: List[float] = field(default_factory=list)
    mission_seconds: float = float("nan")
    path: List[List[float]] = field(default_factory=list)  # driven positions after the pilot
    notes: Dict[str, Any] = field(default_factory=dict)

    def record(self, samples: int, distance: float, scores: Dict[str, float]) -> None:
        self.curve.append({"samples": int(samples), "distance": float(distance), **scores})


def run_file(out: Path, run: Run) -> Path:
    return out / run.peer / run.protocol / run.map / f"{run.method}-seed{run.seed}.json"


def write_run(out: Path, run: Run) -> Path:
    """Write ``run`` atomically; the file records the CPU model and the interpreter."""
    path = run_file(out, run)
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = dict(run.__dict__)
    doc["cpu"] = cpu_model()
    doc["python"] = platform.python_version()
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w") as f:
        json.dump(doc, f, indent=1)
    os.replace(tmp, path)
    return path


def done(out: Path, peer: str, protocol: str, map_name: str, method: str, seed: int) -> bool:
    """True when that run's file exists (harnesses skip finished runs, so a run resumes)."""
    return run_file(out, Run(peer, method, map_name, seed, protocol)).exists()


def pin_to_one_core() -> None:
    """Pin this process to one core (protocol.toml: timing on one core), when the OS allows:
    core ``$PEERS_CORE`` if set (two harnesses at once take one core each), else the last.
    The pools' thread counts are set when this module is imported (``THREAD_VARIABLES``)."""
    if hasattr(os, "sched_setaffinity"):
        cores = sorted(os.sched_getaffinity(0))
        core = int(os.environ.get("PEERS_CORE", cores[-1]))
        if core not in cores:
            raise ValueError(f"PEERS_CORE={core} is not one of this process's cores {cores}")
        os.sched_setaffinity(0, {core})
