#!/usr/bin/env python3
"""The overhead of a Python ``Planner.plan()`` call over the Rust ``OnlinePlanner::plan``.

A closed loop with the default mission (Pareto MCTS, 500 iterations per decision, a 30 x 30
planning grid over 10 km x 10 km) on a smooth field: ``--warmup`` decisions first, then
``--decisions`` timed ones. For each timed decision, the wall time around the Python call
(``time.perf_counter``) is compared with the time the Rust planner measured inside it
(``Plan.elapsed``: model update and search). The difference is what the binding adds: argument
conversion, releasing and re-acquiring the GIL, the planner's lock and building the ``Plan``
object. Reading the plan's arrays afterwards (``waypoints``, ``pareto_set``) is timed
separately, since a caller pays it only for what it reads.

Not part of CI. For steadier figures pin one core:

    taskset -c 0 python python/benches/plan_overhead.py [--decisions 30] [--warmup 5]

It prints the CPU, the load average, and the medians.
"""

import argparse
import os
import platform
import statistics
import sys
import time

import numpy as np

import pmcts


def cpu_model():
    try:
        with open("/proc/cpuinfo") as file:
            for line in file:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def field(x, y):
    return (np.exp(-((x - 7000.0) ** 2 + (y - 7500.0) ** 2) / (2 * 1500.0**2))
            + 0.6 * np.exp(-((x - 2500.0) ** 2 + (y - 6000.0) ** 2) / (2 * 1000.0**2)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=30)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--iterations", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    planner = pmcts.Planner(mission={"search": {"iterations": args.iterations}}, seed=args.seed)
    pose = (1000.0, 1000.0, 0.8)
    walls, rusts, reads = [], [], []
    for decision in range(args.warmup + args.decisions):
        start = time.perf_counter()
        plan = planner.plan(pose)
        wall = time.perf_counter() - start
        start = time.perf_counter()
        waypoints = plan.waypoints
        front = [(child.primitive, child.mean_return, child.visits) for child in plan.pareto_set]
        read = time.perf_counter() - start
        assert plan.iterations == args.iterations and front
        planner.observe(waypoints[:, :2], field(waypoints[:, 0], waypoints[:, 1]))
        pose = plan.path_end
        if decision >= args.warmup:
            walls.append(wall)
            rusts.append(plan.elapsed)
            reads.append(read)

    overheads = [wall - rust for wall, rust in zip(walls, rusts)]
    ratios = [(wall - rust) / rust for wall, rust in zip(walls, rusts)]
    print(f"pmcts {pmcts.__version__}, numpy {np.__version__}, Python {platform.python_version()}")
    print(f"CPU: {cpu_model()}, {os.cpu_count()} logical CPUs, affinity "
          f"{sorted(os.sched_getaffinity(0))}, load average {os.getloadavg()}")
    print(f"{args.decisions} decisions of {args.iterations} iterations after {args.warmup} "
          f"warm-up decisions ({planner.n_samples} samples at the end)")
    print()
    print("| quantity | median | min | max |")
    print("|---|---:|---:|---:|")
    for name, values, unit, scale in [
        ("Python wall time of plan()", walls, "ms", 1e3),
        ("Rust time (Plan.elapsed)", rusts, "ms", 1e3),
        ("overhead (wall - Rust)", overheads, "us", 1e6),
        ("overhead / Rust time", ratios, "%", 100.0),
        ("reading waypoints + pareto_set", reads, "us", 1e6),
    ]:
        print(f"| {name} | {statistics.median(values) * scale:.3f} {unit} "
              f"| {min(values) * scale:.3f} {unit} | {max(values) * scale:.3f} {unit} |")
    median_ratio = statistics.median(ratios)
    print()
    print(f"median overhead {median_ratio * 100:.3f}% of the Rust call "
          f"({'under' if median_ratio < 0.05 else 'OVER'} the 5% target)")
    return 0 if median_ratio < 0.05 else 1


if __name__ == "__main__":
    sys.exit(main())
