#!/usr/bin/env python3
"""A closed loop with pmcts.Planner: a field written as a NumPy function, the planner choosing
where to sample next, and the map it learns.

The "robot" drives each chosen primitive exactly and samples the field, plus a little noise, at
the plan's waypoints; the planner updates its Gaussian process and plans again from the end of
the path. At the end the script prints the RMSE of the estimate against the field on a 60 x 60
grid and, if matplotlib is installed, draws the path over the estimate.

    pip install ./python                       # from the repository root
    python examples/python/closed_loop.py      # 40 decisions of 300 iterations
    python examples/python/closed_loop.py --decisions 5 --iterations 50 --no-plot
"""

import argparse
import sys

import numpy as np

import pmcts

AREA = (0.0, 10_000.0, 0.0, 10_000.0)  # x_min, x_max, y_min, y_max (metres)


def field(x, y):
    """The unknown field: two hotspots on a weak east-west trend (any NumPy function will do)."""
    hotspot = np.exp(-((x - 7000.0) ** 2 + (y - 7500.0) ** 2) / (2 * 1200.0**2))
    second = 0.7 * np.exp(-((x - 2500.0) ** 2 + (y - 5500.0) ** 2) / (2 * 900.0**2))
    return hotspot + second + 0.1 * x / 10_000.0


def cell_centres(shape):
    """The (x, y) centres of a (rows, cols) grid over AREA, row 0 in the south."""
    rows, cols = shape
    x_min, x_max, y_min, y_max = AREA
    xs = x_min + (np.arange(cols) + 0.5) * (x_max - x_min) / cols
    ys = y_min + (np.arange(rows) + 0.5) * (y_max - y_min) / rows
    return np.meshgrid(xs, ys)  # arrays of shape (rows, cols)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=40, help="plans to make (default 40)")
    parser.add_argument("--iterations", type=int, default=300,
                        help="search iterations per plan (default 300)")
    parser.add_argument("--planner", default="pareto_mcts",
                        help="pareto_mcts, information_mcts, ucb_mcts, weighted_sum_mcts, "
                             "lawnmower")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--noise", type=float, default=0.02, help="sensor noise std")
    parser.add_argument("--plot", default="closed_loop.png",
                        help="where to save the figure (needs matplotlib)")
    parser.add_argument("--no-plot", action="store_true", help="do not draw the figure")
    args = parser.parse_args()

    planner = pmcts.Planner(
        mission={"search": {"iterations": args.iterations},
                 "gp": {"refit_every": 5, "refit_min_samples": 20}},
        planner=args.planner, area=AREA, planning_shape=(30, 30), seed=args.seed)
    rng = np.random.default_rng(args.seed)
    pose = (1000.0, 1000.0, np.pi / 4)
    path = [pose[:2]]
    for decision in range(args.decisions):
        plan = planner.plan(pose)
        # Drive the primitive and sample at its waypoints.
        x, y = plan.waypoints[:, 0], plan.waypoints[:, 1]
        values = field(x, y) + args.noise * rng.standard_normal(len(x))
        planner.observe(plan.waypoints[:, :2], values)
        path.extend(plan.waypoints[:, :2])
        pose = plan.path_end
        if decision % 10 == 0 or decision == args.decisions - 1:
            front = [child.primitive for child in plan.pareto_set]
            print(f"decision {decision:3d}: primitive {plan.primitive}, Pareto set {front}, "
                  f"{plan.iterations} iterations in {plan.elapsed * 1e3:.1f} ms, "
                  f"{planner.n_samples} samples")

    planner.update_model()
    shape = (60, 60)
    mean, std = planner.estimate(shape, return_std=True)
    xs, ys = cell_centres(shape)
    truth = field(xs, ys)
    rmse = float(np.sqrt(np.mean((mean - truth) ** 2)))
    print(f"{planner.n_samples} samples: RMSE of the estimate on a {shape[0]} x {shape[1]} grid "
          f"= {rmse:.4f} (field range {truth.min():.2f}..{truth.max():.2f}), "
          f"mean std {std.mean():.4f}")

    if args.no_plot:
        return 0
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no figure")
        return 0
    path = np.asarray(path)
    figure, axes = plt.subplots(1, 2, figsize=(11, 4.8), sharey=True)
    for ax, values, title in [(axes[0], truth, "field"), (axes[1], mean, "estimate")]:
        image = ax.imshow(values, origin="lower", extent=AREA, cmap="viridis")
        ax.plot(path[:, 0], path[:, 1], "w.-", markersize=3, linewidth=0.8)
        ax.set_title(title)
        ax.set_xlabel("x (m)")
        figure.colorbar(image, ax=ax, shrink=0.8)
    axes[0].set_ylabel("y (m)")
    figure.suptitle(f"{args.planner}: {planner.n_samples} samples, RMSE {rmse:.4f}")
    figure.savefig(args.plot, dpi=120, bbox_inches="tight")
    print(f"figure written to {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
