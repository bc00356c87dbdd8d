"""pmcts's planners under the common protocol of the peer comparison (protocol.toml [pmcts]).

Run with the Python package built from this checkout (``bash benchmarks/peers/setup.sh pmcts``
installs it into ``target/peers/pmcts/venv``)::

    target/peers/pmcts/venv/bin/python benchmarks/peers/run_pmcts.py \\
        --out results/peers --maps N17E073 N43W080 N45W123 N47W124 --seeds 0-9

One mission per map, seed and planner: the 50 pilot readings of the AK protocol (the first
draws of ``RandomState(seed)``, as in every harness), then the online planner drives from the
pilot's end, (0, 0) heading +y, taking readings every 1.1 units along its primitives until the
mission holds 700. The map (the model's mean and the standard deviation of a noisy reading) is
scored on the AK grid after the pilot and every 50 samples. One JSON file per mission
(common.write_run); finished missions are skipped, so a run resumes.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any, Dict, List

# common first: it sets the pools (rayon's too) to one thread before NumPy and pmcts load.
sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

import numpy as np  # noqa: E402
import pmcts  # noqa: E402


def mission_settings(protocol: Dict[str, Any], samples: int) -> Dict[str, Any]:
    """The mission's defaults with every length scaled by ``length_scale_factor``.

    The readings are grey levels (0-255), so the GP standardises them (``normalize_output``,
    the documented option for fields in raw units); the other GP settings keep their defaults,
    which then refer to standardised values.
    """
    f = protocol["pmcts"]["length_scale_factor"]
    defaults = pmcts.Planner().mission
    robot, gp = defaults["robot"], defaults["gp"]
    x, y, theta = protocol["common"]["start"]
    return {
        "sample_budget": samples,
        "start": {"x": x, "y": y, "theta": theta},
        "robot": {
            "turning_radius": robot["turning_radius"] * f,
            "sampling_interval": robot["sampling_interval"] * f,
            "primitives": {
                **robot["primitives"],
                "lengths": [v * f for v in robot["primitives"]["lengths"]],
            },
        },
        "sensor": {"noise_std": protocol["common"]["noise_std"]},
        "gp": {
            "length_scale": gp["length_scale"] * f,
            "length_scale_bounds": [v * f for v in gp["length_scale_bounds"]],
            "normalize_output": True,
        },
    }


def planner_settings(protocol: Dict[str, Any], kind: str) -> Dict[str, Any]:
    """The planner's defaults, its lengths (a lawnmower's lane ``spacing``) scaled likewise."""
    settings = dict(pmcts.Planner(planner=kind).planner)
    if settings.get("spacing") is not None:
        settings["spacing"] *= protocol["pmcts"]["length_scale_factor"]
    return {k: v for k, v in settings.items() if v is not None}


class Mission:
    """One pmcts mission: the planner, the terrain, the readings and the scores so far."""

    def __init__(self, protocol: Dict[str, Any], map_name: str, seed: int, planner: str,
                 samples: int, iterations: int | None, variant: Dict[str, Any] | None = None):
        c = protocol["common"]
        self.terrain = common.Terrain.load(protocol, map_name)
        self.grid = common.evaluation_grid(protocol)
        self.truth = self.terrain.truth(self.grid)
        self.noise = c["noise_std"]
        self.every = c["evaluation"]["every"]
        self.samples = samples
        self.rng = np.random.RandomState(seed)
        pilot = common.bezier_pilot(c["task_extent"], c["pilot_samples"])
        readings = self.terrain.sense(pilot, self.rng, self.noise)
        mission = mission_settings(protocol, samples)
        if iterations is not None:
            mission["search"] = {"iterations": iterations}
        variant = variant or {}
        if variant.get("kernel") is not None:
            mission["gp"]["kernel"] = variant["kernel"]
        if variant.get("sampling_interval") is not None:
            mission["robot"]["sampling_interval"] = variant["sampling_interval"]
        rows, cols = protocol["pmcts"]["planning_grid"]
        self.planner = pmcts.Planner(mission=mission, planner=planner_settings(protocol, planner),
                                     area=tuple(c["task_extent"]), planning_shape=(rows, cols),
                                     seed=seed)
        self.planner.observe(pilot, readings)
        self.y = list(readings)
        self.path: List[List[float]] = [list(pilot[-1])]
        self.driven = 0.0
        self.scoring = 0.0
        self.run = common.Run("pmcts", method_name(planner, variant), map_name, seed, "common")
        self.run.notes = {"mission": self.planner.mission, "planner": self.planner.planner,
                          "samples": samples, "motions": {}, "variant": variant}
        self.score()

    def score(self) -> None:
        t0 = time.perf_counter()
        mean, std = self.planner.predict(self.grid, return_std=True, include_noise=True)
        scores = common.metrics(mean, std, self.truth, np.array(self.y))
        self.run.record(len(self.y), common.arc_length(np.array(self.path)), scores)
        self.scoring += time.perf_counter() - t0

    def take(self, points: np.ndarray) -> None:
        """Read at ``points`` in order, scoring whenever the count reaches a multiple of 50."""
        while len(points) and len(self.y) < self.samples:
            room = min(self.every - len(self.y) % self.every, self.samples - len(self.y))
            part, points = points[:room], points[room:]
            values = self.terrain.sense(part, self.rng, self.noise)
            self.planner.observe(part, values)
            self.y.extend(values)
            self.path.extend(part.tolist())
            if len(self.y) % self.every == 0 or len(self.y) == self.samples:
                self.score()

    def drive(self) -> None:
        pose = tuple(self.planner.mission["start"][k] for k in ("x", "y", "theta"))
        motions = self.run.notes["motions"]
        start, scoring = time.perf_counter(), self.scoring
        while len(self.y) < self.samples:
            t0 = time.perf_counter()
            plan = self.planner.plan(pose)
            self.run.decision_seconds.append(time.perf_counter() - t0)
            motions[plan.motion] = motions.get(plan.motion, 0) + 1
            points = plan.waypoints[:, :2]
            if len(points) == 0:
                raise RuntimeError(f"a {plan.motion} with no samples at {pose}")
            self.take(points)
            if len(self.y) < self.samples:
                self.driven += plan.path_length
            pose = plan.path_end
        self.run.mission_seconds = time.perf_counter() - start - (self.scoring - scoring)
        self.run.notes["driven_full_plans"] = self.driven
        self.run.path = self.path[1:]


def method_name(planner: str, variant: Dict[str, Any] | None) -> str:
    """The run's method: the planner, and the isolation variant if any (protocol amendment 8),
    e.g. ``pareto_mcts-matern32`` or ``pareto_mcts-interval0.55``."""
    variant = variant or {}
    name = planner
    if variant.get("kernel") is not None:
        name += f"-{variant['kernel']}"
    if variant.get("sampling_interval") is not None:
        name += f"-interval{variant['sampling_interval']:g}"
    return name


def parse_seeds(text: str) -> List[int]:
    """``"0-9"`` or ``"0,3,5"``."""
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def main(argv: List[str] | None = None) -> int:
    protocol = common.load_protocol()
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=common.ROOT / "results/peers")
    ap.add_argument("--maps", nargs="+", default=protocol["common"]["maps"])
    ap.add_argument("--seeds", type=parse_seeds, default=protocol["common"]["seeds"])
    ap.add_argument("--planners", nargs="+", default=protocol["pmcts"]["planners"])
    ap.add_argument("--samples", type=int, default=protocol["common"]["samples"],
                    help="samples of a mission, pilot included (smoke runs only; default 700)")
    ap.add_argument("--iterations", type=int, default=None,
                    help="search iterations a decision (default: the mission's default)")
    ap.add_argument("--kernel", choices=["rbf", "matern12", "matern32", "matern52"],
                    default=None, help="isolation variant: the GP's kernel (amendment 8)")
    ap.add_argument("--sampling-interval", type=float, default=None,
                    help="isolation variant: units between readings (amendment 8; default 1.1)")
    args = ap.parse_args(argv)
    variant = {"kernel": args.kernel, "sampling_interval": args.sampling_interval}
    if all(v is None for v in variant.values()):
        variant = None
    common.pin_to_one_core()
    # Seed by seed over the maps, so that a run cut short still covers every map.
    for seed in args.seeds:
        for map_name in args.maps:
            for planner in args.planners:
                method = method_name(planner, variant)
                if common.done(args.out, "pmcts", "common", map_name, method, seed):
                    continue
                m = Mission(protocol, map_name, seed, planner, args.samples, args.iterations,
                            variant)
                m.drive()
                path = common.write_run(args.out, m.run)
                last = m.run.curve[-1]
                print(f"{map_name} seed {seed} {method}: rmse {last['rmse']:.2f} at "
                      f"{last['samples']} samples, {last['distance']:.1f} units, "
                      f"{m.run.mission_seconds:.1f} s -> {path}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
