"""PyPolo 0.0.3 as published (the attentive-kernels experiments), timed, in the common layout.

Run with the PyPolo venv's interpreter from the project root, e.g.::

    target/peers/pypolo/venv/bin/python benchmarks/peers/run_pypolo.py \\
        --out results/peers --maps N17E073 N43W080 N45W123 N47W124 \\
        --seeds 0-9 --runs myopic-rbf myopic-ak

Each run is one mission of ``experiments/main.py`` of the fetched copy of
Weizhe-Chen/attentive_kernels (``--ak-dir``, default ``target/peers/attentive_kernels``),
imported as a module from its ``experiments/`` directory (which is also the working directory
while it runs, so that ``../data/srtm`` and ``./configs/<kernel>.yaml`` resolve). PyPolo's
settings come from ``pypolo.experiments.argparser.parse_arguments`` on the argv that
``reproduce.sh`` uses::

    --config ./configs/<kernel>.yaml --env-name <map> --strategy <strategy> --seed <seed>

(plus ``--max-num-samples N`` when ``--samples N`` is given, for smoke tests only). The harness
repeats ``main.main()`` and ``main.run()`` call for call, in the same order, with main.py's own
functions (``get_sensor``, ``get_pilot_data``, ``get_robot``, ``get_model``, ``get_evaluator``,
``get_strategy``); the only additions are clocks around ``strategy.get`` (one decision, the
myopic robot's simulated driving included), ``model.optimize`` and ``evaluator.eval_prediction``.
Nothing of PyPolo or main.py is changed; ``main.save`` (PyPolo's own output files) is not
called. ``--check-main`` runs main.py itself in a subprocess and compares its metrics.csv and
log.npz with the harness's mission, value for value.

Scoring (protocol.toml [common.evaluation]): PyPolo evaluates after the pilot fit and after
every decision; each evaluation is rescored with ``common.metrics`` from the model's predictive
mean and std on ``common.evaluation_grid`` (checked identical to PyPolo's evaluator grid, and
the truth to ``common.Terrain``), and PyPolo's own Evaluator values are kept next to them. The
curve has one row per multiple of 50 samples up to the budget: the last evaluation at or below
that count (``samples_actual``). A myopic mission whose last batch passes the budget is scored at
the budget from its records; its final count and scores are in ``notes``. Distance is the arc
length through the sampled positions after the pilot, from the pilot's end (0, 0); random and
active sampling teleport, so their distance is null.

Every run is pinned to one core with one torch thread (``common.pin_to_one_core``). Finished
runs (their JSON exists) are skipped, so an interrupted batch resumes.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import importlib.util
import inspect
import json
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional, Sequence, Tuple

# common first: it sets the pools to one thread before NumPy loads.
sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

import numpy as np  # noqa: E402

PEER = "pypolo"
PROTOCOL = "common"
STRATEGIES = ("myopic", "active", "random")
KERNELS = ("rbf", "ak", "gibbs", "dkl")
TELEPORTING = ("active", "random")
METRICS = ("rmse", "smse", "nlpd", "msll", "mae")
PYPOLO_METRICS = ("smse", "msll", "nlpd", "rmse", "mae")  # metrics.csv column order
DEFAULT_AK_DIR = common.ROOT / "target" / "peers" / "attentive_kernels"

# main.run() of attentive_kernels HEAD 1ccb725; the harness refuses another main.py.
EXPECTED_RUN_SOURCE = '''\
def run(args, rng, model, strategy, sensor, evaluator, logger):
    while model.num_train < args.max_num_samples:
        x_new = strategy.get(model=model)
        y_new = sensor.sense(x_new, rng).reshape(-1, 1)
        model.add_data(x_new, y_new)
        model.optimize(num_iter=len(y_new), verbose=False)
        mean, std, error = evaluator.eval_prediction(model)
        logger.append(mean, std, error, x_new, y_new, model.num_train)
        pypolo.experiments.utilities.print_metrics(model, evaluator)
'''


# ----------------------------------------------------------------------------------------------
# Loading main.py and PyPolo's arguments


@contextlib.contextmanager
def working_dir(path: Path) -> Iterator[None]:
    """Run the block with ``path`` as the working directory."""
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


@contextlib.contextmanager
def quiet(enabled: bool) -> Iterator[None]:
    """Send PyPolo's and main.py's prints to /dev/null when ``enabled``."""
    if not enabled:
        yield
        return
    with open(os.devnull, "w") as sink, contextlib.redirect_stdout(sink):
        yield


def load_main(ak_dir: Path) -> Any:
    """Import ``<ak_dir>/experiments/main.py`` as a module and check that its ``run`` is the
    published one (the harness repeats it with clocks added)."""
    path = ak_dir / "experiments" / "main.py"
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: fetch Weizhe-Chen/attentive_kernels there")
    spec = importlib.util.spec_from_file_location("ak_experiments_main", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    if inspect.getsource(module.run) != EXPECTED_RUN_SOURCE:
        raise RuntimeError(f"{path}: run() differs from the published main.py; refusing to run")
    module.SHA256 = hashlib.sha256(path.read_bytes()).hexdigest()
    module.PATH = path
    return module


def pypolo_argv(strategy: str, kernel: str, map_name: str, seed: int,
                samples: Optional[int]) -> List[str]:
    """The argv of reproduce.sh for one run (plus ``--max-num-samples`` for smoke tests)."""
    argv = ["--config", f"./configs/{kernel}.yaml", "--env-name", map_name,
            "--strategy", strategy, "--seed", str(seed)]
    if samples is not None:
        argv += ["--max-num-samples", str(samples)]
    return argv


def parse_pypolo_args(argv: Sequence[str]) -> Any:
    """``pypolo.experiments.argparser.parse_arguments()`` on ``argv`` (it reads sys.argv);
    call inside the experiments directory."""
    import pypolo

    saved = sys.argv
    sys.argv = ["main.py", *argv]
    try:
        return pypolo.experiments.argparser.parse_arguments()
    finally:
        sys.argv = saved


# ----------------------------------------------------------------------------------------------
# One mission: main.main() and main.run(), call for call, with clocks


def timed_loop(args: Any, rng: Any, model: Any, strategy: Any, sensor: Any, evaluator: Any,
               logger: Any) -> Dict[str, Any]:
    """main.run(), the same calls in the same order, timing each strategy.get (one decision),
    model.optimize and evaluator.eval_prediction. Returns the clocks."""
    import pypolo

    decision, decision_cpu, optimise, evaluate = [], [], [], []
    start, start_cpu = time.perf_counter(), time.process_time()
    while model.num_train < args.max_num_samples:
        t, c = time.perf_counter(), time.process_time()
        x_new = strategy.get(model=model)
        decision.append(time.perf_counter() - t)
        decision_cpu.append(time.process_time() - c)
        y_new = sensor.sense(x_new, rng).reshape(-1, 1)
        model.add_data(x_new, y_new)
        t = time.perf_counter()
        model.optimize(num_iter=len(y_new), verbose=False)
        optimise.append(time.perf_counter() - t)
        t = time.perf_counter()
        mean, std, error = evaluator.eval_prediction(model)
        evaluate.append(time.perf_counter() - t)
        logger.append(mean, std, error, x_new, y_new, model.num_train)
        pypolo.experiments.utilities.print_metrics(model, evaluator)
    loop, loop_cpu = time.perf_counter() - start, time.process_time() - start_cpu
    return {"decision": decision, "decision_cpu": decision_cpu, "optimise": optimise,
            "evaluate": evaluate, "loop": loop, "loop_cpu": loop_cpu}


def simulate(main_mod: Any, argv: Sequence[str]) -> Dict[str, Any]:
    """main.main() up to (not including) save(), with clocks; call inside experiments/.

    Returns args, the environment matrix, x_init, the evaluator and logger (which hold every
    evaluation, prediction and sample) and the clocks: ``pilot_fit`` (get_model: the GP built
    on the pilot and its 50 Adam iterations), ``loop`` (main.py's "Time used") and the
    per-decision lists of :func:`timed_loop`.
    """
    import pypolo

    args = parse_pypolo_args(argv)
    rng = pypolo.experiments.utilities.seed_everything(args.seed)
    data_path = "../data/srtm"
    Path(data_path).mkdir(exist_ok=True, parents=True)
    env = pypolo.experiments.environments.get_environment(args.env_name, data_path)
    sensor = main_mod.get_sensor(args, env)
    x_init, y_init = main_mod.get_pilot_data(args, rng, sensor)
    robot = main_mod.get_robot(x_init, args)
    t, c = time.perf_counter(), time.process_time()
    model = main_mod.get_model(args, x_init, y_init)
    pilot_fit, pilot_fit_cpu = time.perf_counter() - t, time.process_time() - c
    evaluator = main_mod.get_evaluator(args, sensor)
    logger = pypolo.experiments.Logger(evaluator.eval_outputs)
    mean, std, error = evaluator.eval_prediction(model)
    logger.append(mean, std, error, x_init, y_init, model.num_train)
    strategy = main_mod.get_strategy(args, rng, robot)
    clocks = timed_loop(args, rng, model, strategy, sensor, evaluator, logger)
    clocks["pilot_fit"], clocks["pilot_fit_cpu"] = pilot_fit, pilot_fit_cpu
    return {"args": args, "env": env, "x_init": x_init, "evaluator": evaluator,
            "logger": logger, "clocks": clocks}


# ----------------------------------------------------------------------------------------------
# Scoring in the common layout


def check_common_ground(protocol: Dict[str, Any], map_name: str, mission: Dict[str, Any]) -> None:
    """Raise unless PyPolo's map, evaluation grid and truth are the common protocol's."""
    terrain = common.Terrain.load(protocol, map_name)
    evaluator = mission["evaluator"]
    grid = common.evaluation_grid(protocol)
    problems = []
    if not np.array_equal(terrain.matrix, mission["env"]):
        problems.append("the map differs from protocol.toml's map file")
    if not np.array_equal(grid, evaluator.eval_inputs):
        problems.append("PyPolo's evaluation grid differs from common.evaluation_grid")
    elif not np.array_equal(terrain.truth(grid), evaluator.eval_outputs.ravel()):
        problems.append("PyPolo's truth on the grid differs from common.Terrain.truth")
    if not np.allclose(mission["x_init"], common.bezier_pilot(protocol["common"]["task_extent"],
                                                              len(mission["x_init"]))):
        problems.append("PyPolo's pilot differs from common.bezier_pilot")
    if problems:
        raise RuntimeError(f"{map_name}: " + "; ".join(problems))


def evaluation_rows(mission: Dict[str, Any], teleports: bool) -> List[Dict[str, Any]]:
    """One row per PyPolo evaluation: samples, distance, the common metrics from the logged
    predictive mean and std, and PyPolo's Evaluator values (``<metric>_pypolo``)."""
    ev, log = mission["evaluator"], mission["logger"]
    truth = ev.eval_outputs.ravel()
    readings = np.concatenate([np.ravel(y) for y in log.ys])
    path = np.vstack([mission["x_init"][-1:], *log.xs[1:]]) if len(log.xs) > 1 else None
    rows = []
    for i, n in enumerate(log.nums):
        if int(n) != int(ev.nums[i]):
            raise RuntimeError("logger and evaluator disagree on the sample counts")
        row: Dict[str, Any] = {"samples": int(n)}
        after = int(n) - len(mission["x_init"])
        row["distance"] = None if teleports else (
            0.0 if after == 0 else common.arc_length(path[: after + 1]))
        row.update(common.metrics(log.means[i], log.stds[i], truth, readings[: int(n)]))
        for name in PYPOLO_METRICS:
            row[f"{name}_pypolo"] = float(getattr(ev, f"{name}s")[i])
        rows.append(row)
    return rows


def curve_rows(rows: List[Dict[str, Any]], every: int, budget: int) -> List[Dict[str, Any]]:
    """Rows at every multiple of ``every`` up to ``budget``: the last evaluation at or below
    that count, its count in ``samples_actual``."""
    curve = []
    for k in range(every, budget + 1, every):
        below = [r for r in rows if r["samples"] <= k]
        if not below:
            continue
        last = below[-1]
        row = {"samples": k, "samples_actual": last["samples"], "distance": last["distance"]}
        row.update({m: last[m] for m in METRICS})
        row["rmse_pypolo"] = last["rmse_pypolo"]
        curve.append(row)
    return curve


def max_differences(rows: List[Dict[str, Any]]) -> Dict[str, float]:
    """Largest |common - PyPolo| of each metric over all evaluations."""
    return {m: max(abs(r[m] - r[f"{m}_pypolo"]) for r in rows) for m in METRICS}


def to_run(protocol: Dict[str, Any], main_mod: Any, mission: Dict[str, Any], strategy: str,
           kernel: str, map_name: str, seed: int, samples: Optional[int]) -> common.Run:
    """The mission in the common layout (see the module docstring for the fields)."""
    import pypolo
    import torch

    check_common_ground(protocol, map_name, mission)
    args, clocks, log = mission["args"], mission["clocks"], mission["logger"]
    teleports = strategy in TELEPORTING
    rows = evaluation_rows(mission, teleports)
    budget = int(args.max_num_samples)
    curve = curve_rows(rows, int(protocol["common"]["evaluation"]["every"]), budget)
    diffs = max_differences(rows)
    tol = {m: 1e-9 * max(1.0, max(abs(r[m]) for r in rows)) for m in METRICS}
    if any(diffs[m] > tol[m] for m in METRICS):
        print(f"WARNING {map_name} {strategy}-{kernel} seed {seed}: common metrics differ "
              f"from PyPolo's Evaluator: {diffs}", file=sys.stderr)
    path = np.vstack(log.xs[1:]) if len(log.xs) > 1 else np.zeros((0, 2))
    mission_s = clocks["pilot_fit"] + clocks["loop"]
    notes = {
        "argv": pypolo_argv(strategy, kernel, map_name, seed, samples),
        "samples_override": samples, "max_num_samples": budget,
        "final_samples": rows[-1]["samples"], "final": rows[-1], "all_rows": rows,
        "batch_sizes": [len(x) for x in log.xs[1:]],
        "optimize_seconds": clocks["optimise"], "eval_seconds": clocks["evaluate"],
        "pilot_fit_seconds": clocks["pilot_fit"], "loop_seconds": clocks["loop"],
        "mission_seconds_without_eval": mission_s - float(np.sum(clocks["evaluate"])),
        "decision_cpu_seconds": clocks["decision_cpu"],
        "mission_cpu_seconds": clocks["pilot_fit_cpu"] + clocks["loop_cpu"],
        "max_abs_diff_common_vs_pypolo": diffs,
        "timing": "decision = strategy.get (candidates, prediction, myopic driving); mission = "
                  "get_model (pilot fit, 50 Adam iterations) + loop (main.py's 'Time used': "
                  "decisions, sensing, optimize, evaluation, logging); wall clock (perf_counter), "
                  "with process CPU time alongside (*_cpu_seconds) since other jobs may "
                  "share the core",
        "main_py": str(main_mod.PATH), "main_py_sha256": main_mod.SHA256,
        "versions": {"pypolo": pypolo.__version__, "torch": torch.__version__,
                     "numpy": np.__version__},
        "torch_threads": torch.get_num_threads(), "affinity": sorted(os.sched_getaffinity(0)),
    }
    return common.Run(peer=PEER, method=f"{strategy}-{kernel}", map=map_name, seed=seed,
                      protocol=PROTOCOL, curve=curve, decision_seconds=clocks["decision"],
                      mission_seconds=mission_s, path=path.tolist(), notes=notes)


# ----------------------------------------------------------------------------------------------
# Runs, the main.py check, the command line


def run_one(protocol: Dict[str, Any], main_mod: Any, ak_dir: Path, strategy: str, kernel: str,
            map_name: str, seed: int, samples: Optional[int],
            verbose: bool) -> Tuple[common.Run, Dict[str, Any]]:
    """Simulate one mission in experiments/ and put it in the common layout."""
    argv = pypolo_argv(strategy, kernel, map_name, seed, samples)
    with working_dir(ak_dir / "experiments"), quiet(not verbose):
        mission = simulate(main_mod, argv)
    return to_run(protocol, main_mod, mission, strategy, kernel, map_name, seed, samples), mission


def run_main_py(ak_dir: Path, argv: Sequence[str], out_dir: Path) -> Tuple[float, str]:
    """main.py itself, unmodified, in a subprocess (same core, one thread); wall time, stdout."""
    cmd = [sys.executable, "main.py", *argv, "--output-dir", str(out_dir) + "/"]
    t = time.perf_counter()
    done = subprocess.run(cmd, cwd=ak_dir / "experiments", capture_output=True, text=True)
    wall = time.perf_counter() - t
    if done.returncode != 0:
        raise RuntimeError(f"main.py failed ({done.returncode}):\n{done.stderr[-3000:]}")
    return wall, done.stdout


def compare_with_main(mission: Dict[str, Any], save_dir: Path) -> Dict[str, Any]:
    """Compare the harness's evaluations and samples with main.py's metrics.csv and log.npz."""
    ev, log = mission["evaluator"], mission["logger"]
    table = np.atleast_2d(np.loadtxt(save_dir / "metrics.csv", delimiter=","))
    ours = np.column_stack([ev.nums] + [getattr(ev, f"{m}s") for m in PYPOLO_METRICS])
    with open(save_dir / "metrics.csv") as f:
        csv_lines = [ln.strip() for ln in f if not ln.startswith("#")]
    our_lines = [",".join("%.8f" % v for v in row) for row in ours]
    npz = np.load(save_dir / "log.npz")
    result = {"rows_main": len(table), "rows_harness": len(ours),
              "csv_identical": csv_lines == our_lines}
    if table.shape == ours.shape:
        diff = np.abs(table - ours).max(axis=0)
        result["max_abs_diff"] = dict(zip(("samples",) + PYPOLO_METRICS, map(float, diff)))
        result["max_abs_diff_note"] = "metrics.csv holds %.8f: up to 5e-9 is its rounding"
    result["xs_identical"] = bool(np.array_equal(npz["xs"], np.vstack(log.xs)))
    result["ys_identical"] = bool(np.array_equal(npz["ys"], np.vstack(log.ys)))
    if npz["means"].shape == np.hstack(log.means).shape:
        result["means_max_abs_diff"] = float(np.abs(npz["means"] - np.hstack(log.means)).max())
        result["stds_max_abs_diff"] = float(np.abs(npz["stds"] - np.hstack(log.stds)).max())
    result["match"] = result["csv_identical"] and result["xs_identical"] and result["ys_identical"]
    return result


def check_main(protocol: Dict[str, Any], main_mod: Any, ak_dir: Path, out: Path, strategy: str,
               kernel: str, map_name: str, seed: int, samples: Optional[int],
               verbose: bool) -> Dict[str, Any]:
    """Run main.py unmodified for one run and the harness for the same run; compare.

    Writes the harness's run (unless its file exists) and a report
    ``<out>/pypolo/check_main/<map>-<strategy>-<kernel>-seed<seed>.json``."""
    argv = pypolo_argv(strategy, kernel, map_name, seed, samples)
    with tempfile.TemporaryDirectory(prefix="pypolo-main-") as tmp:
        wall_main, stdout = run_main_py(ak_dir, argv, Path(tmp))
        t = time.perf_counter()
        run, mission = run_one(protocol, main_mod, ak_dir, strategy, kernel, map_name, seed,
                               samples, verbose)
        wall_harness = time.perf_counter() - t
        save_dir = Path(tmp) / str(seed) / map_name / strategy / kernel
        result = compare_with_main(mission, save_dir)
    used = [ln for ln in stdout.splitlines() if ln.startswith("Time used")]
    result.update({"argv": argv, "wall_seconds_main_py": wall_main,
                   "main_py_time_used": used[-1] if used else None,
                   "wall_seconds_harness": wall_harness,
                   "harness_loop_seconds": run.notes["loop_seconds"],
                   "harness_mission_seconds": run.mission_seconds,
                   "final_samples": run.notes["final_samples"],
                   "rmse_at_budget": run.curve[-1]["rmse"]})
    existing = existing_budget_matches(out, run.method, map_name, seed, samples)
    if existing is None:
        common.write_run(out, run)
    result["run_file"] = {None: "written", True: "existed, kept",
                          False: "existed with another --samples, kept"}[existing]
    report = out / PEER / "check_main" / f"{map_name}-{strategy}-{kernel}-seed{seed}.json"
    report.parent.mkdir(parents=True, exist_ok=True)
    report.write_text(json.dumps(result, indent=1))
    return result


def existing_budget_matches(out: Path, method: str, map_name: str, seed: int,
                            samples: Optional[int]) -> Optional[bool]:
    """None when the run has no file yet; else whether its file was made with the same
    ``--samples`` (a smoke run must not stand in for a full one, nor the reverse)."""
    if not common.done(out, PEER, PROTOCOL, map_name, method, seed):
        return None
    path = common.run_file(out, common.Run(PEER, method, map_name, seed, PROTOCOL))
    with open(path) as f:
        return json.load(f)["notes"].get("samples_override") == samples


def parse_seeds(specs: Sequence[str]) -> List[int]:
    """'0-9', '3', '0,2,5' (any mix) -> sorted unique seeds."""
    seeds = set()
    for spec in specs:
        for part in spec.split(","):
            lo, _, hi = part.partition("-")
            seeds.update(range(int(lo), int(hi or lo) + 1))
    return sorted(seeds)


def parse_method(text: str) -> Tuple[str, str]:
    """'myopic-rbf' -> ('myopic', 'rbf'), checked against PyPolo's strategies and kernels."""
    strategy, _, kernel = text.partition("-")
    if strategy not in STRATEGIES or kernel not in KERNELS:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected <strategy>-<kernel> with strategy in {STRATEGIES} and kernel "
            f"in {KERNELS}")
    return strategy, kernel


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=textwrap.dedent(__doc__.split("\n\n")[0]),
        epilog="See the module docstring (python -m pydoc) for what is run, timed and scored.")
    parser.add_argument("--out", type=Path, required=True,
                        help="results directory; runs go to <out>/pypolo/common/<map>/"
                             "<strategy>-<kernel>-seed<seed>.json")
    parser.add_argument("--maps", nargs="+", default=None,
                        help="maps (default: protocol.toml's four)")
    parser.add_argument("--seeds", nargs="+", default=["0-9"],
                        help="seeds: '0-9', '0,3', '2' (default 0-9)")
    parser.add_argument("--runs", nargs="+", type=parse_method, default=[("myopic", "rbf"),
                        ("myopic", "ak")], metavar="STRATEGY-KERNEL",
                        help="e.g. myopic-rbf myopic-ak active-rbf random-ak (default: the "
                             "required myopic-rbf myopic-ak)")
    parser.add_argument("--samples", type=int, default=None,
                        help="override max-num-samples (700 in the configs) for smoke tests; "
                             "recorded in notes")
    parser.add_argument("--ak-dir", type=Path, default=DEFAULT_AK_DIR,
                        help="the fetched attentive_kernels copy (default %(default)s)")
    parser.add_argument("--check-main", action="store_true",
                        help="for each selected run: also run main.py unmodified in a "
                             "subprocess and compare its metrics.csv and log.npz")
    parser.add_argument("--verbose", action="store_true", help="show PyPolo's own prints")
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    import torch

    common.pin_to_one_core()
    torch.set_num_threads(1)
    protocol = common.load_protocol()
    out, ak_dir = args.out.resolve(), args.ak_dir.resolve()
    main_mod = load_main(ak_dir)
    maps = args.maps or protocol["common"]["maps"]
    failures = 0
    for seed in parse_seeds(args.seeds):
        for map_name in maps:
            for strategy, kernel in args.runs:
                method = f"{strategy}-{kernel}"
                if args.check_main:
                    res = check_main(protocol, main_mod, ak_dir, out, strategy, kernel,
                                     map_name, seed, args.samples, args.verbose)
                    failures += not res["match"]
                    print(f"check-main {map_name} {method} seed {seed}: "
                          f"{'MATCH' if res['match'] else 'MISMATCH'} {res}", flush=True)
                    continue
                same = existing_budget_matches(out, method, map_name, seed, args.samples)
                if same is not None:
                    print(f"skip {map_name} {method} seed {seed}: " + (
                        "done" if same else "ERROR: its file has another --samples; "
                        "not overwritten"), flush=True)
                    failures += not same
                    continue
                run, _ = run_one(protocol, main_mod, ak_dir, strategy, kernel, map_name, seed,
                                 args.samples, args.verbose)
                path = common.write_run(out, run)
                last = run.curve[-1]
                print(f"{map_name} {method} seed {seed}: {run.mission_seconds:.1f} s mission "
                      f"({run.notes['loop_seconds']:.1f} s loop), rmse {last['rmse']:.3f} at "
                      f"{last['samples_actual']} (final {run.notes['final_samples']}) -> {path}",
                      flush=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
