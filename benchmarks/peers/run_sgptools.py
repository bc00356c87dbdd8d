"""SGP-Tools 2.0.7 as published (benchmarks/IPP.py) and at the common budget, in the common layout.

Run with the SGP-Tools venv's interpreter from the project root, e.g.::

    target/peers/sgptools/venv/bin/python benchmarks/peers/run_sgptools.py published \\
        --out results/peers --maps N17E073 --methods ContinuousSGP
    target/peers/sgptools/venv/bin/python benchmarks/peers/run_sgptools.py common \\
        --out results/peers --maps N17E073 N43W080 N45W123 N47W124 --seeds 0-9 \\
        --methods ContinuousSGP

Mode ``published`` (protocol.toml [sgptools]) is IPP.py's single-robot, point-sensing
(sampling_rate 2), no-budget benchmark on the AK maps. IPP.py is imported from the v2.0.7
benchmarks copy (``--ipp-dir``); its IPPBenchmark is subclassed: ``__init__`` is IPP.py:28-86 with
``Dataset(data=np.load(map))`` (as objectives.py:72-75 does; IPP.py:71 only reads .tif) and the
``self.fname += '_B'`` fix, ``run`` is IPP.py:88-150 replayed call for call for one Monte-Carlo
repeat at a time (IPP.run reads a module-global ``methods`` that exists only under
``__main__`` and writes its JSON only per N), and ``evaluate`` (IPP.py:157-201, its metrics) is
inherited unchanged. Seeds as IPP.py: ``np.random.seed(1234); tf.random.set_seed(1234)`` once
per map (a fresh IPP.py process per dataset), then the repeats are consecutive draws of that
stream in IPP.py's order (repeat, then N, then the methods in IPP.py's list order). The method
list and the waypoint list change the stream (each method's constructor draws its k-means
initialisation from it), so they are recorded in ``notes.stream``, and a map counts as done only
when every (method, repeat) file exists with the same stream; a map is always rerun whole. The
TSP does not: OR-Tools draws nothing and, without a budget, IPP.py never uses its path
(``--no-tsp`` skips it; checked: same results). The dataset (train, test and candidate pixels)
and the oracle are drawn first and so are the same for any method list. One file per (map,
method, repeat): ``seed`` is the repeat index, one curve row per N. GreedySGP draws nothing
that its result depends on (its k-means initialisation is overwritten by the greedy picks, and
the dataset and oracle do not depend on the stream), so its ten repeats are identical (checked):
``--methods GreedySGP --repeats 1`` gives the published values of every repeat.

Mode ``common`` (protocol.toml [sgptools.at_common_budget]): per map and seed, the AK pilot
(``common.bezier_pilot``, its noise the first draw of ``RandomState(seed)``), then one path
planned offline from (0, 0) with SGP-Tools' oracle hyperparameters (get_model_params on 1000
noise-free pixels of the task extent), its readings drawn from the same rng, and a GPR with the
oracle kernel and oracle noise variance on pilot + first k path readings scored on the AK grid
every 50 samples. Coordinates are AK units, unscaled; labels are standardised with the mean and
std of the 1000 oracle pixels (as SGP-Tools' Dataset does) and mapped back to grey levels. The
oracle pixels, ContinuousSGP's X_objective (the same pixels, as IPP.py's X_train) and GreedySGP's
candidates are drawn per seed from ``np.random.seed(1234 + seed)``. ContinuousSGP fixes its first
waypoint at (0, 0) with IPPTransform's ``Xu_fixed`` (AIPP.py's mechanism); its samples are the
points of ``IPPTransform.expand`` (sampling_rate points a segment), each joint once and the start
(the pilot's last sample) dropped: 66 waypoints give 65 x 10 = 650 samples, the budget (the
protocol's 65 waypoints would give 640; amended before any run). Samples outside the task extent are read at its nearest point; the distance is
taken along the planned path.

Every process is pinned to one core with one TF thread. Finished runs are skipped.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import defaultdict
from copy import deepcopy
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

os.environ.setdefault("TF_ENABLE_ONEDNN_OPTS", "0")  # as IPP.py:3
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")

# common first: it sets the BLAS, OpenMP and TF pools to one thread before NumPy and TF load.
sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

import numpy as np  # noqa: E402

PEER = "sgptools"
# IPP.py:242-249, the method list of the single-robot point-sensing no-budget benchmark, in
# its order (the order in which the methods draw from the shared random stream).
IPP_METHODS = ("DiscreteSGP", "BayesianOpt", "CMA", "GreedyObjective", "GreedySGP",
               "ContinuousSGP")
PUBLISHED_DEFAULT = ("GreedySGP", "ContinuousSGP")
COMMON_METHODS = ("ContinuousSGP", "GreedySGP")
DEFAULT_IPP_DIR = common.ROOT / "target" / "peers" / "sgp-tools-v2.0.7" / "benchmarks"
IPP_SEED = 1234  # IPP.py:22-23
DESIGN_SEED = 1234  # common mode: np.random/tf seed of run `seed` is DESIGN_SEED + seed
IPP_MAX_DIST = 350  # IPP.py:218, one robot
IPP_TSP_TIME_LIMIT = 30  # IPP.py:226-227, one robot

IPP: Any = None  # the imported IPP.py module (load_ipp)
tf: Any = None
gpflow: Any = None


def load_ipp(ipp_dir: Path) -> Any:
    """Pin to one core, one TF thread, then import IPP.py (which seeds and sets gpflow's floor)."""
    global IPP, tf, gpflow
    common.pin_to_one_core()
    import tensorflow as _tf
    _tf.config.threading.set_intra_op_parallelism_threads(1)
    _tf.config.threading.set_inter_op_parallelism_threads(1)
    if not (ipp_dir / "IPP.py").exists():
        raise FileNotFoundError(f"{ipp_dir}/IPP.py is missing (see benchmarks/peers/INSTALL.md)")
    sys.path.insert(0, str(ipp_dir))
    import IPP as _ipp  # noqa: E402  IPP.py:21-23 runs here
    IPP, tf, gpflow = _ipp, _tf, _ipp.gpflow
    return _ipp


def reseed(seed: int) -> None:
    """``np.random.seed(seed); tf.random.set_seed(seed)`` as IPP.py:22-23."""
    np.random.seed(seed)
    tf.random.set_seed(seed)


def parse_seeds(specs: Sequence[str]) -> List[int]:
    """'0-9', '3', '0,2,5' (any mix) -> sorted unique ints."""
    out = set()
    for spec in specs:
        for part in str(spec).split(","):
            part = part.strip()
            if not part:
                continue
            if "-" in part:
                lo, hi = part.split("-", 1)
                out.update(range(int(lo), int(hi) + 1))
            else:
                out.add(int(part))
    return sorted(out)


def ak_units_per_pixel(protocol: Dict[str, Any], shape: Tuple[int, int]) -> float:
    """Length of one map pixel in AK units (map extent width / columns; 22 / 360)."""
    xmin, xmax, ymin, ymax = protocol["common"]["map_extent"]
    if not np.isclose((xmax - xmin) / shape[1], (ymax - ymin) / shape[0]):
        raise ValueError("non-square pixels")
    return (xmax - xmin) / shape[1]


# ----------------------------------------------------------------------------------------------
# Mode "published": IPP.py on the AK maps.
# ----------------------------------------------------------------------------------------------

def make_benchmark_class() -> type:
    """IPP.IPPBenchmark with the .npy dataset loading and a one-repeat ``run``."""

    class NpyIPPBenchmark(IPP.IPPBenchmark):
        """IPP.py's benchmark fed ``Dataset(data=matrix)``; ``evaluate`` is IPP.py's own."""

        def __init__(self, matrix: np.ndarray, name: str, xrange: Sequence[int],
                     methods: Sequence[str], tsp: bool = True):
            """IPP.py:28-86 with ``Dataset(data=matrix)``; ``tsp=False`` skips the unused TSP."""
            # IPP.py:51-86 for num_robots 1, sampling_rate 2, no budget, max_dist 350, 30 s TSP.
            self.num_mc, self.num_robots, self.sampling_rate = 1, 1, 2
            self.xrange, self.distance_budget = list(xrange), False
            self.tsp_time_limit, self.max_dist, self.verbose = IPP_TSP_TIME_LIMIT, IPP_MAX_DIST, False
            self.fname = f"IPP-{name}_{self.num_robots}R_{self.sampling_rate}S"
            if self.distance_budget:
                self.fname += "_B"  # IPP.py:61-62 defect (`fname += '_B'`) fixed
            self.continuous_sening = self.sampling_rate > 2
            self.dataset = IPP.Dataset(data=matrix)  # IPP.py:71 reads .tif only
            start = time.time()
            _, self.noise_variance_opt, self.kernel_opt = IPP.get_model_params(
                *self.dataset.get_train(), verbose=True)
            self.gp_time = time.time() - start
            print(f"GP Training Time: {self.gp_time:.2f}")
            self.methods, self.tsp = list(methods), tsp
            self.results = {n: {m: defaultdict(list) for m in methods} for n in self.xrange}
            self.lengths = {n: defaultdict(list) for n in self.xrange}
            self.cpu = {n: defaultdict(list) for n in self.xrange}

        def run_repeat(self) -> None:
            """One Monte-Carlo repeat of IPP.py:89-150, call for call."""
            for num_waypoints in self.xrange:
                print(f"\nNum Waypoints: {num_waypoints}", flush=True)
                Xu_init = IPP.get_inducing_pts(self.dataset.X_train,
                                               num_waypoints * self.num_robots, random=True)
                if self.tsp:  # draws nothing; its path is unused without a budget
                    Xu_init, _ = IPP.run_tsp(Xu_init, num_vehicles=self.num_robots,
                                             max_dist=self.max_dist, resample=num_waypoints,
                                             time_limit=self.tsp_time_limit)
                transform = IPP.IPPTransform(num_robots=self.num_robots,
                                             sampling_rate=self.sampling_rate)
                print(f"Path length(s): {transform.distance(Xu_init.reshape(-1, 2))}")
                for method in self.methods:
                    X_objective = self.dataset.candidates
                    backend = method
                    if method in ("ContinuousSGP", "DiscreteSGP"):
                        X_objective = self.dataset.X_train
                    if method == "DiscreteSGP":
                        backend = "ContinuousSGP"
                    model = IPP.get_method(backend)(num_waypoints, X_objective, self.kernel_opt,
                                                    self.noise_variance_opt, transform,
                                                    num_robots=self.num_robots)
                    start, cpu = time.time(), time.process_time()
                    solution = model.optimize()
                    ipp_time, cpu = time.time() - start, time.process_time() - cpu
                    constraint = model.transform.constraints(solution.reshape(-1, 2))
                    self.evaluate(solution, num_waypoints, method, constraint > -10.0,
                                  ipp_time, self.gp_time)
                    self.lengths[num_waypoints][method].append(
                        common.arc_length(np.asarray(solution[0])))
                    self.cpu[num_waypoints][method].append(cpu)

    return NpyIPPBenchmark


def published_runs(bench: Any, name: str, protocol: Dict[str, Any], stream: Dict[str, Any],
                   repeat: int) -> List[common.Run]:
    """The Runs (one per method) of Monte-Carlo repeat ``repeat`` from ``bench.results``."""
    y_scale = float(bench.dataset.y_scaler.scale_[0])
    x_scale = float(bench.dataset.X_scaler.scale_[0])  # pixels per SGP-Tools unit (isotropic)
    ak_per_unit = x_scale * ak_units_per_pixel(protocol, bench.dataset.y.shape)
    kernel = bench.kernel_opt
    runs = []
    for method in bench.methods:
        run = common.Run(PEER, method, name, repeat, "published")
        for n in bench.xrange:
            res, length = bench.results[n][method], bench.lengths[n][method][repeat]
            run.curve.append({
                "waypoints": n, "samples": n, "distance": length * ak_per_unit,
                "distance_sgp": length, "rmse": res["RMSE"][repeat] * y_scale,
                "rmse_sgp": res["RMSE"][repeat], "smse_sgp": res["SMSE"][repeat],
                "nlpd_sgp": res["NLPD"][repeat], "ipp_seconds": res["IPPTime"][repeat],
                "ipp_cpu_seconds": bench.cpu[n][method][repeat],
            })
        run.decision_seconds = [row["ipp_seconds"] for row in run.curve]
        run.mission_seconds = float(sum(run.decision_seconds))
        run.notes = {
            "stream": stream, "repeat": repeat, "param_seconds": bench.gp_time,
            "units": "rmse in grey levels (rmse_sgp x y scaler scale); *_sgp in SGP-Tools' "
                     "standardised units (its metrics: SMSE = mean(err^2/var), NLPD with the "
                     "latent variance); distance in AK units (22/360 per pixel), distance_sgp "
                     "in SGP-Tools' units",
            "mission_seconds": "sum of IPPTime over the rows (each row is its own plan)",
            "y_scale": y_scale, "y_mean": float(bench.dataset.y_scaler.mean_[0]),
            "x_scale_pixels_per_unit": x_scale, "ak_units_per_sgp_unit": ak_per_unit,
            "oracle": "get_model_params on SGP-Tools' 1000 noise-free train pixels",
            "oracle_noise_variance": float(bench.noise_variance_opt),
            "oracle_lengthscale": float(np.squeeze(kernel.lengthscales.numpy())),
            "oracle_variance": float(kernel.variance.numpy()),
            "scored_on": "2500 random pixels of the whole raster (IPP.py), noise-free readings",
        }
        runs.append(run)
    return runs


def done_with(out: Path, run: common.Run, key: str, value: Any) -> bool:
    """True when ``run``'s file exists and its ``notes[key]`` equals ``value`` (so that a run
    made with other settings, e.g. a smoke test, is redone rather than skipped)."""
    import json
    path = common.run_file(out, run)
    if not path.exists():
        return False
    with open(path) as f:
        return json.load(f).get("notes", {}).get(key) == value


def published_done(out: Path, name: str, methods: Sequence[str], repeats: int,
                   stream: Dict[str, Any]) -> bool:
    """True when every (method, repeat) file of map ``name`` exists with the same stream."""
    return all(done_with(out, common.Run(PEER, m, name, r, "published"), "stream", stream)
               for m in methods for r in range(repeats))


def run_published(args: argparse.Namespace, protocol: Dict[str, Any]) -> None:
    """IPP.py's benchmark per map, the repeats in order, one file per method and repeat."""
    methods = [m for m in IPP_METHODS if m in args.methods]  # IPP.py's order
    stream = {"methods": methods, "waypoints": list(args.waypoints), "repeats": args.repeats,
              "seed": IPP_SEED}
    cls = None
    for name in args.maps:
        if published_done(args.out, name, methods, args.repeats, stream):
            print(f"[published] {name}: done, skipped", flush=True)
            continue
        cls = cls or make_benchmark_class()
        reseed(IPP_SEED)  # as a fresh IPP.py process for this dataset
        matrix = np.load(common.map_path(protocol, name))
        bench = cls(matrix, name, args.waypoints, methods, tsp=not args.no_tsp)
        for r in range(args.repeats):
            start = time.time()
            bench.run_repeat()
            for run in published_runs(bench, name, protocol, stream, r):
                common.write_run(args.out, run)
            print(f"[published] {name} repeat {r}: {time.time() - start:.1f} s", flush=True)


# ----------------------------------------------------------------------------------------------
# Mode "common": one offline path at the common budget.
# ----------------------------------------------------------------------------------------------

def task_pixels(terrain: common.Terrain, task_extent: Sequence[float]) -> np.ndarray:
    """(x, y) of the map cells lying in the task extent, at positions Terrain reads as that cell."""
    rows, cols = terrain.matrix.shape
    xs = terrain.extent[0] + (np.arange(cols) + 0.5) * terrain.x_cell
    ys = terrain.extent[2] + (np.arange(rows) + 0.5) * terrain.y_cell
    xmin, xmax, ymin, ymax = task_extent
    xs = xs[(xs >= xmin) & (xs <= xmax)]
    ys = ys[(ys >= ymin) & (ys <= ymax)]
    xx, yy = np.meshgrid(xs, ys)
    return np.column_stack((xx.ravel(), yy.ravel()))


def common_design(terrain: common.Terrain, protocol: Dict[str, Any], seed: int,
                  args: argparse.Namespace) -> Dict[str, Any]:
    """SGP-Tools' data of one mission: 1000 oracle pixels (ContinuousSGP's X_objective, as
    IPP.py's X_train), GreedySGP's candidate pixels, the label scaler and the oracle fit."""
    reseed(DESIGN_SEED + seed)
    pixels = task_pixels(terrain, protocol["common"]["task_extent"])
    # As sgptools.utils.data.Dataset: random pixels drawn with get_inducing_pts(random=True).
    X_train = IPP.get_inducing_pts(pixels, args.num_train, random=True)
    candidates = IPP.get_inducing_pts(pixels, args.greedy_candidates, random=True)
    y = terrain.truth(X_train)
    mu, sd = float(y.mean()), float(y.std())
    start = time.time()
    _, noise, kernel = IPP.get_model_params(X_train, ((y - mu) / sd)[:, None], verbose=False)
    oracle_seconds = time.time() - start
    return {"X_train": X_train, "candidates": candidates, "mu": mu, "sd": sd,
            "noise": float(noise), "kernel": kernel, "oracle_seconds": oracle_seconds}


def plan_continuous(design: Dict[str, Any], protocol: Dict[str, Any],
                    args: argparse.Namespace) -> Dict[str, Any]:
    """ContinuousSGP: ``--csgp-waypoints`` waypoints, the first fixed at the start (Xu_fixed),
    continuous sensing (sampling_rate 11), the distance budget with weight 250."""
    start = np.asarray(protocol["common"]["start"][:2], dtype=np.float64)
    budget = float(protocol["sgptools"]["at_common_budget"]["distance_budget"])
    transform = IPP.IPPTransform(sampling_rate=args.sampling_rate, distance_budget=budget,
                                 constraint_weight=args.constraint_weight, num_robots=1,
                                 Xu_fixed=start.reshape(1, 1, 2))
    t0, c0 = time.time(), time.process_time()
    X_init = None
    if args.csgp_init == "tsp":  # SGP-Tools' start-node TSP path (run_tsp start_nodes)
        nodes = IPP.get_inducing_pts(design["X_train"], args.csgp_waypoints)
        paths, _ = IPP.run_tsp(nodes, num_vehicles=1, start_nodes=start.reshape(1, 2),
                               resample=args.csgp_waypoints, time_limit=IPP_TSP_TIME_LIMIT)
        X_init = paths[0]
    model = IPP.get_method("ContinuousSGP")(
        args.csgp_waypoints, design["X_train"], deepcopy(design["kernel"]), design["noise"],
        transform, num_robots=1, X_init=X_init)
    solution = model.optimize()
    seconds, cpu = time.time() - t0, time.process_time() - c0
    waypoints = np.asarray(solution, dtype=np.float64).reshape(-1, 2)
    dense = np.asarray(transform.expand(tf.constant(waypoints)), dtype=np.float64)
    keep = np.ones(len(dense), dtype=bool)
    keep[1:] = np.any(dense[1:] != dense[:-1], axis=1)  # a joint is sampled once
    samples = dense[keep]
    if np.allclose(samples[0], start):
        samples = samples[1:]  # the start is the pilot's last sample
    return {"waypoints": waypoints, "path": waypoints, "samples": samples, "seconds": seconds,
            "cpu_seconds": cpu, "expanded_points": int(len(dense)),
            "constraint": float(transform.constraints(tf.constant(waypoints)))}


def plan_greedy(design: Dict[str, Any], protocol: Dict[str, Any],
                args: argparse.Namespace) -> Dict[str, Any]:
    """GreedySGP: ``--greedy-waypoints`` of the candidate pixels (X_objective = candidates, as
    IPP.py), point sensing, the distance budget with weight 250; visited in its order from the
    start. No Xu_fixed: with point sensing it would overwrite the first greedy pick, so the
    budget term of its ELBO covers the path through the picks (padded with the first pick, as
    GreedySGP._objective does), not the leg from the start to the first pick."""
    start = np.asarray(protocol["common"]["start"][:2], dtype=np.float64)
    budget = float(protocol["sgptools"]["at_common_budget"]["distance_budget"])
    transform = IPP.IPPTransform(sampling_rate=2, distance_budget=budget,
                                 constraint_weight=args.constraint_weight, num_robots=1)
    model = IPP.get_method("GreedySGP")(
        args.greedy_waypoints, design["candidates"], deepcopy(design["kernel"]),
        design["noise"], transform, num_robots=1)
    t0, c0 = time.time(), time.process_time()
    solution = model.optimize(optimizer=args.greedy_optimizer)
    seconds, cpu = time.time() - t0, time.process_time() - c0
    waypoints = np.asarray(solution, dtype=np.float64).reshape(-1, 2)
    return {"waypoints": waypoints, "path": np.vstack([start, waypoints]),
            "samples": waypoints, "seconds": seconds, "cpu_seconds": cpu,
            "expanded_points": int(len(waypoints)),
            "constraint": float(transform.constraints(tf.constant(waypoints)))}


PLANNERS = {"ContinuousSGP": plan_continuous, "GreedySGP": plan_greedy}


def predict(design: Dict[str, Any], X: np.ndarray, y: np.ndarray,
            grid: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """GPR with the oracle kernel and noise (SGP-Tools' get_reconstruction) on standardised
    readings; mean and noisy-reading std in grey levels."""
    mu, sd, noise = design["mu"], design["sd"], design["noise"]
    mean, var = IPP.get_reconstruction((X, ((y - mu) / sd)[:, None]), grid, noise,
                                       design["kernel"])
    return mean.ravel() * sd + mu, np.sqrt(var.ravel() + noise) * sd


def cumulative_distance(start: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Arc length from ``start`` through ``points`` (n, 2) to each point, with 0 first (n + 1)."""
    steps = np.hypot(*np.diff(np.vstack([start, points]), axis=0).T)
    return np.concatenate([[0.0], np.cumsum(steps)])


def score_curve(terrain: common.Terrain, protocol: Dict[str, Any], design: Dict[str, Any],
                pilot: Tuple[np.ndarray, np.ndarray], path: Tuple[np.ndarray, np.ndarray],
                cum: np.ndarray) -> Tuple[List[Dict[str, float]], float]:
    """Rows after the pilot and every 50 path samples (and at the last), refit-free;
    ``cum[k]`` is the distance driven to the k-th path sample."""
    grid = common.evaluation_grid(protocol)
    truth = terrain.truth(grid)
    every = int(protocol["common"]["evaluation"]["every"])
    (Xp, yp), (Xs, ys) = pilot, path
    ks = list(range(0, len(Xs) + 1, every))
    if ks[-1] != len(Xs):
        ks.append(len(Xs))
    rows, seconds = [], 0.0
    for k in ks:
        X, y = np.vstack([Xp, Xs[:k]]), np.concatenate([yp, ys[:k]])
        t0 = time.time()
        mean, std = predict(design, X, y, grid)
        seconds += time.time() - t0
        rows.append({"samples": int(len(Xp) + k), "distance": float(cum[k]),
                     **common.metrics(mean, std, truth, y)})
    return rows, seconds


def common_notes(method: str, design: Dict[str, Any], plan: Dict[str, Any], clipped: int,
                 n_path: int, args: argparse.Namespace) -> Dict[str, Any]:
    """What a common-mode run records besides its curve."""
    sd, kernel = design["sd"], design["kernel"]
    return {
        "oracle": f"get_model_params on {args.num_train} noise-free pixels of the task extent "
                  "(SGP-Tools' published evaluation: it knows these noise-free values)",
        "oracle_seconds": design["oracle_seconds"],
        "plan_cpu_seconds": plan["cpu_seconds"],
        "oracle_lengthscale_ak": float(np.squeeze(kernel.lengthscales.numpy())),
        "oracle_variance_std_units": float(kernel.variance.numpy()),
        "oracle_noise_variance_std_units": design["noise"],
        "oracle_noise_std_grey": float(np.sqrt(design["noise"]) * sd),
        "label_mean": design["mu"], "label_std": sd,
        "map_model": "GPR, oracle kernel and oracle noise variance, no refit; std of a noisy "
                     "reading (oracle noise added)",
        "path_samples": n_path, "expanded_points": plan["expanded_points"],
        "clipped_to_task_extent": clipped, "path_length": common.arc_length(plan["path"]),
        "distance": "along the planned path (unclipped) to each sample; samples outside the "
                    "task extent are read at the nearest point of the extent",
        "budget_constraint": plan["constraint"], "budget_satisfied": plan["constraint"] > -10.0,
        "settings": method_settings(method, args),
    }


def method_settings(method: str, args: argparse.Namespace) -> Dict[str, Any]:
    """The settings a common-mode run of ``method`` depends on (recorded; compared on resume)."""
    shared = {"num_train": args.num_train, "constraint_weight": args.constraint_weight,
              "design_seed": DESIGN_SEED}
    if method == "ContinuousSGP":
        return {**shared, "csgp_waypoints": args.csgp_waypoints,
                "sampling_rate": args.sampling_rate, "csgp_init": args.csgp_init}
    return {**shared, "greedy_waypoints": args.greedy_waypoints,
            "greedy_candidates": args.greedy_candidates,
            "greedy_optimizer": args.greedy_optimizer}


def run_common_one(terrain: common.Terrain, protocol: Dict[str, Any], design: Dict[str, Any],
                   name: str, method: str, seed: int, args: argparse.Namespace) -> common.Run:
    """One common-protocol mission of ``method``: pilot, offline plan, readings, curve."""
    c = protocol["common"]
    noise_std = float(c["noise_std"])
    start = np.asarray(c["start"][:2], dtype=np.float64)
    pilot = common.bezier_pilot(c["task_extent"], int(c["pilot_samples"]))
    rng = np.random.RandomState(seed)
    y_pilot = terrain.sense(pilot, rng, noise_std)  # the first draw of rng
    reseed(DESIGN_SEED + seed)
    plan = PLANNERS[method](design, protocol, args)
    xmin, xmax, ymin, ymax = c["task_extent"]
    budget = int(protocol["sgptools"]["at_common_budget"]["samples_after_pilot"])
    raw = plan["samples"][:budget]
    samples = np.column_stack((np.clip(raw[:, 0], xmin, xmax), np.clip(raw[:, 1], ymin, ymax)))
    clipped = int(np.sum(np.any(samples != raw, axis=1)))
    y_path = terrain.sense(samples, rng, noise_std)
    rows, fit_seconds = score_curve(terrain, protocol, design, (pilot, y_pilot),
                                    (samples, y_path), cumulative_distance(start, raw))
    run = common.Run(PEER, method, name, seed, "common", curve=rows)
    run.decision_seconds = [plan["seconds"]]
    run.mission_seconds = plan["seconds"] + fit_seconds
    run.path = plan["path"].tolist()
    run.notes = common_notes(method, design, plan, clipped, len(samples), args)
    return run


def run_common(args: argparse.Namespace, protocol: Dict[str, Any]) -> None:
    """Every (map, seed, method) of the common mode; the oracle fit is shared by the methods."""
    for name in args.maps:
        terrain = None
        for seed in args.seeds:
            todo = [m for m in args.methods if not done_with(
                args.out, common.Run(PEER, m, name, seed, "common"), "settings",
                method_settings(m, args))]
            if not todo:
                print(f"[common] {name} seed {seed}: done, skipped", flush=True)
                continue
            terrain = terrain or common.Terrain.load(protocol, name)
            design = common_design(terrain, protocol, seed, args)
            for method in todo:
                run = run_common_one(terrain, protocol, design, name, method, seed, args)
                common.write_run(args.out, run)
                last = run.curve[-1]
                print(f"[common] {name} seed {seed} {method}: plan {run.decision_seconds[0]:.1f} s,"
                      f" mission {run.mission_seconds:.1f} s, rmse {last['rmse']:.3f} at "
                      f"{last['samples']} samples, {last['distance']:.1f} units", flush=True)


# ----------------------------------------------------------------------------------------------

def parse_args(argv: Optional[Sequence[str]] = None) -> argparse.Namespace:
    """The command line (see --help)."""
    protocol = common.load_protocol()
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="Modes: 'published' (protocol.toml [sgptools]) and "
                                       "'common' ([sgptools.at_common_budget]).")
    p.add_argument("mode", choices=("published", "common"))
    p.add_argument("--out", type=Path, default=common.ROOT / "results" / "peers",
                   help="results root (default results/peers)")
    p.add_argument("--maps", nargs="+", default=protocol["common"]["maps"])
    p.add_argument("--methods", nargs="+", default=None,
                   help=f"published: any of {', '.join(IPP_METHODS)} (default "
                        f"{' '.join(PUBLISHED_DEFAULT)}; run in IPP.py's order); common: "
                        f"{' '.join(COMMON_METHODS)} (default both)")
    p.add_argument("--ipp-dir", type=Path, default=DEFAULT_IPP_DIR,
                   help="SGP-Tools v2.0.7 benchmarks/ (holds IPP.py)")
    g = p.add_argument_group("published")
    lo, hi, step = protocol["sgptools"]["waypoints"]
    g.add_argument("--waypoints", type=int, nargs="+", default=list(range(lo, hi + 1, step)),
                   help=f"numbers of waypoints (default {lo}..{hi} step {step}, IPP.py:221-222)")
    g.add_argument("--repeats", type=int, default=int(protocol["sgptools"]["repeats"]),
                   help="Monte-Carlo repeats (default 10, IPP.py --num_mc)")
    g.add_argument("--no-tsp", action="store_true",
                   help="skip IPP.py's TSP of the initial path (unused without a budget, draws "
                        "nothing: same results, less time)")
    g = p.add_argument_group("common")
    g.add_argument("--seeds", nargs="+", default=["0-9"], help="'0-9', '0,3', '2' (default 0-9)")
    g.add_argument("--num-train", type=int, default=1000, help="oracle / X_objective pixels")
    g.add_argument("--csgp-waypoints", type=int, default=66, help="ContinuousSGP waypoints, "
                   "the fixed start included (default 66: 650 samples)")
    g.add_argument("--sampling-rate", type=int, default=11, help="ContinuousSGP (default 11)")
    g.add_argument("--csgp-init", choices=("kmeans", "tsp"), default="kmeans",
                   help="kmeans: IPP.py's (X_init None); tsp: run_tsp from the start")
    g.add_argument("--greedy-waypoints", type=int, default=650)
    g.add_argument("--greedy-candidates", type=int, default=2000)
    g.add_argument("--greedy-optimizer", default="naive", help="apricot optimizer (default "
                   "naive, SGP-Tools' default)")
    g.add_argument("--constraint-weight", type=float, default=250.0, help="IPP.py:114")
    args = p.parse_args(argv)
    allowed = IPP_METHODS if args.mode == "published" else COMMON_METHODS
    args.methods = args.methods or list(PUBLISHED_DEFAULT if args.mode == "published" else COMMON_METHODS)
    bad = [m for m in args.methods if m not in allowed]
    if bad:
        p.error(f"unknown methods for {args.mode}: {bad}")
    args.seeds = parse_seeds(args.seeds)
    return args


def main(argv: Optional[Sequence[str]] = None) -> None:
    """Entry point."""
    args = parse_args(argv)
    protocol = common.load_protocol()
    load_ipp(args.ipp_dir)
    print(f"cpu: {common.cpu_model()}; affinity {sorted(os.sched_getaffinity(0))}", flush=True)
    if args.mode == "published":
        run_published(args, protocol)
    else:
        run_common(args, protocol)


if __name__ == "__main__":
    main()
