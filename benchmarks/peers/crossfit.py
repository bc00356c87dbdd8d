"""Where a method's advantage comes from: its samples, or its model? Cross-fitting.

Takes the samples of finished missions (the pilot and the positions a method sampled, from its
run files) and maps them with another method's model, so that "where the samples are" (the
planner) and "what the model makes of them" (the kernel and its training) separate:

    # pmcts's model (RBF, marginal-likelihood refit as the planner's) on every method's samples
    target/peers/pmcts/venv/bin/python benchmarks/peers/crossfit.py --model pmcts-rbf
    # PyPolo's attentive kernel (or RBF), trained as PyPolo trains it, on every method's samples
    target/peers/pypolo/venv/bin/python benchmarks/peers/crossfit.py --model pypolo-ak

Readings: the truth at the sampled positions plus the common noise, drawn from
``RandomState(seed)`` pilot first and then the path in its order. For pmcts's and SGP-Tools'
missions these are the readings the robot took, value for value (an SGP-Tools run file holds
its waypoints; its samples are rebuilt from them, ``sgptools_samples``); PyPolo's robot drew
candidates from the same stream between readings, so for its missions the noise is a fresh draw
of the same law.

``pmcts-rbf``: ``pmcts.GaussianProcess`` with the planner's GP settings (run_pmcts.py) and one
hyperparameter fit of the planner's refit rule on all samples. ``pypolo-<kernel>``: PyPolo's
``GPR`` built by the attentive-kernels ``main.py`` from the pilot (50 Adam iterations), then fed
the path in batches, one Adam iteration per sample (main.py's loop): a PyPolo mission's own
batches, or batches of 5 for a pmcts mission (its decisions read 3, 5 or 7 samples). Scored on
the AK grid with common.metrics. Output: ``<out>/crossfit/<model>/<map>/<peer>-<method>-seed<s>.json``
(skipped when present); report.py tabulates them.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
from pathlib import Path
from typing import Any, Dict, List, Tuple

# common first: it sets the pools to one thread before NumPy loads.
sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

import numpy as np  # noqa: E402

SOURCES = ("pmcts/pareto_mcts", "pmcts/information_mcts", "pypolo/myopic-ak", "pypolo/myopic-rbf")


def sgptools_samples(run: Dict[str, Any], task_extent) -> np.ndarray:
    """The sample positions of an SGP-Tools common-budget run, whose file holds its waypoints:
    ``IPPTransform.expand`` at the run's sampling rate (points evenly spaced along each segment,
    its ends included; checked against SGP-Tools' own to 4e-15), each joint once and the start
    dropped, as run_sgptools.py takes them, read at the nearest point of the task extent."""
    waypoints = np.asarray(run["path"], dtype=float).reshape(-1, 2)
    rate = int(run["notes"]["settings"]["sampling_rate"])
    a, b = waypoints[:-1], waypoints[1:]
    if np.any(np.all(a == b, axis=1)):
        raise ValueError(f"{run['map']} seed {run['seed']}: a segment of length 0 (the harness "
                         "samples its joint once); not reconstructed")
    k = np.arange(1, rate)[None, :, None] / (rate - 1)
    samples = (a[:, None, :] + (b - a)[:, None, :] * k).reshape(-1, 2)
    if len(samples) != run["notes"]["path_samples"]:
        raise ValueError(f"{len(samples)} samples reconstructed, the run took "
                         f"{run['notes']['path_samples']}")
    xmin, xmax, ymin, ymax = task_extent
    return np.column_stack((np.clip(samples[:, 0], xmin, xmax), np.clip(samples[:, 1], ymin, ymax)))


def samples_of(protocol: Dict[str, Any], terrain: common.Terrain,
               run: Dict[str, Any]) -> Tuple[np.ndarray, np.ndarray, List[int]]:
    """Positions, readings and the batches (sizes after the pilot) of a finished mission."""
    c = protocol["common"]
    pilot = common.bezier_pilot(c["task_extent"], c["pilot_samples"])
    if run["peer"] == "sgptools":
        path = sgptools_samples(run, c["task_extent"])
    else:
        path = np.asarray(run["path"], dtype=float).reshape(-1, 2)
    path = path[: c["samples"] - len(pilot)]
    rng = np.random.RandomState(run["seed"])
    readings = np.concatenate([terrain.sense(pilot, rng, c["noise_std"]),
                               terrain.sense(path, rng, c["noise_std"])])
    rows = run.get("notes", {}).get("all_rows")
    if rows:
        counts = [r["samples"] for r in rows if r["samples"] <= len(pilot) + len(path)]
        batches = [b - a for a, b in zip(counts, counts[1:]) if b > a]
    else:
        batches = [5] * (len(path) // 5) + ([len(path) % 5] if len(path) % 5 else [])
    return np.vstack([pilot, path]), readings, batches


def fit_pmcts(protocol: Dict[str, Any], x: np.ndarray, y: np.ndarray,
              seed: int) -> Tuple[np.ndarray, np.ndarray, Dict[str, float]]:
    """The map, predictive std and the refit's hyperparameters (in standardised units)."""
    import pmcts
    import run_pmcts

    gp = run_pmcts.mission_settings(protocol, protocol["common"]["samples"])["gp"]
    defaults = pmcts.Planner().mission["gp"]
    model = pmcts.GaussianProcess("rbf", defaults["signal_variance"], gp["length_scale"],
                                  defaults["noise_variance"], normalize_output=True).fit(x, y)
    model.fit_hyperparameters(
        restarts=defaults["refit_restarts"], seed=seed,
        max_iterations=defaults["refit_max_iterations"],
        bounds={"length_scale": tuple(gp["length_scale_bounds"]),
                "signal_variance": tuple(defaults["signal_variance_bounds"]),
                "noise_variance": tuple(defaults["noise_variance_bounds"])})
    mean, std = model.predict(common.evaluation_grid(protocol), return_std=True,
                              include_noise=True)
    fitted = {"length_scale": float(model.length_scale),
              "signal_variance": float(model.signal_variance),
              "noise_variance": float(model.noise_variance),
              "length_scale_bounds": list(gp["length_scale_bounds"])}
    return mean, std, fitted


@functools.lru_cache(maxsize=None)
def ak_main() -> Any:
    """The attentive-kernels main.py module, loaded once (run_pypolo.load_main checks it)."""
    import run_pypolo

    return run_pypolo.load_main(run_pypolo.DEFAULT_AK_DIR)


def fit_pypolo(protocol: Dict[str, Any], kernel: str, x: np.ndarray, y: np.ndarray,
               batches: List[int], seed: int, map_name: str) -> Tuple[np.ndarray, np.ndarray]:
    import pypolo
    import run_pypolo

    ak_dir = run_pypolo.DEFAULT_AK_DIR
    with run_pypolo.working_dir(ak_dir / "experiments"):
        main_mod = ak_main()
        args = run_pypolo.parse_pypolo_args(run_pypolo.pypolo_argv("myopic", kernel, map_name, seed, None))
        pypolo.experiments.utilities.seed_everything(seed)
        n0 = protocol["common"]["pilot_samples"]
        model = main_mod.get_model(args, x[:n0], y[:n0].reshape(-1, 1))
        start = n0
        for size in batches:
            model.add_data(x[start:start + size], y[start:start + size].reshape(-1, 1))
            model.optimize(num_iter=size, verbose=False)
            start += size
        mean, std = model(common.evaluation_grid(protocol))
    return np.asarray(mean).ravel(), np.asarray(std).ravel()


def main(argv: List[str] | None = None) -> int:
    protocol = common.load_protocol()
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True, choices=["pmcts-rbf", "pypolo-ak", "pypolo-rbf"])
    ap.add_argument("--results", type=Path, default=common.ROOT / "results/peers")
    ap.add_argument("--sources", nargs="+", default=list(SOURCES))
    ap.add_argument("--maps", nargs="+", default=protocol["common"]["maps"])
    ap.add_argument("--seeds", type=int, nargs="+", default=protocol["common"]["seeds"])
    args = ap.parse_args(argv)
    common.pin_to_one_core()
    terrains = {m: common.Terrain.load(protocol, m) for m in args.maps}
    grid = common.evaluation_grid(protocol)
    for seed in args.seeds:
        for map_name in args.maps:
            truth = terrains[map_name].truth(grid)
            for source in args.sources:
                peer, method = source.split("/")
                src = args.results / peer / "common" / map_name / f"{method}-seed{seed}.json"
                out = (args.results / "crossfit" / args.model / map_name
                       / f"{peer}-{method}-seed{seed}.json")
                if out.exists() or not src.exists():
                    continue
                with open(src) as f:
                    run = json.load(f)
                x, y, batches = samples_of(protocol, terrains[map_name], run)
                if args.model == "pmcts-rbf":
                    mean, std, fitted = fit_pmcts(protocol, x, y, seed)
                else:
                    fitted = {}
                    mean, std = fit_pypolo(protocol, args.model.split("-")[1], x, y, batches,
                                           seed, map_name)
                scores = common.metrics(mean, std, truth, y)
                out.parent.mkdir(parents=True, exist_ok=True)
                doc = {"model": args.model, "source": source, "map": map_name, "seed": seed,
                       "samples": len(y), "batches": len(batches), **scores,
                       "source_rmse": run["curve"][-1]["rmse"], "hyperparameters": fitted}
                out.write_text(json.dumps(doc, indent=1))
                print(f"{args.model} on {source} {map_name} seed {seed}: rmse {scores['rmse']:.2f} "
                      f"(the mission's own map {doc['source_rmse']:.2f})", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
