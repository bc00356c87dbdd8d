"""Times the authors' Pareto MCTS demo (Weizhe-Chen/ParetoMCTS, its ``ParetoUCT`` as published)
on the problem of pmcts's ``search_fixed_map_hotspot`` benchmark (benches/src/hotspot.rs):
two 100 x 100 maps of 6 Gaussian bumps each, 5 steering actions over [-0.1, 0.1] rad of 10 unit
steps, rollouts of 5 primitives, 1000 iterations, from (50, 50, 0), no obstacles.

Usage (see README.md beside this file)::

    python time_pareto_uct.py PATH_TO_ParetoMCTS [--searches 5] [--seed 7]

Prints one line: the median wall time of ``--searches`` searches, in seconds. The maps are drawn
from ``--seed`` with numpy (the same distribution as the Rust benchmark's, not the same values:
the demo's run time does not depend on where the bumps are, only on the tree it grows).
"""

import argparse
import statistics
import sys
import time

import numpy as np

SIZE = 100
BUMPS = 6


def bump_map(rng):
    """A SIZE x SIZE map of BUMPS Gaussian bumps, as benches/src/hotspot.rs draws them."""
    centres = rng.uniform(0.0, SIZE, size=(BUMPS, 2))
    spreads = 5.0 + 15.0 * rng.uniform(size=BUMPS)
    amplitudes = 0.5 + 0.5 * rng.uniform(size=BUMPS)
    cells = np.arange(SIZE) + 0.5
    x, y = np.meshgrid(cells, cells)
    value = np.zeros((SIZE, SIZE))
    for (cx, cy), s, a in zip(centres, spreads, amplitudes):
        value += a * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2.0 * s * s))
    return value


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("repo", help="a checkout of Weizhe-Chen/ParetoMCTS")
    parser.add_argument("--searches", type=int, default=5)
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    if args.searches < 1:
        parser.error("--searches must be at least 1")
    # The demo was written for numpy < 1.24, which still had the `np.int` alias it uses.
    if not hasattr(np, "int"):
        np.int = int
    sys.path.insert(0, args.repo)
    from pmcts.planners import ParetoUCT

    class Timed(ParetoUCT):
        """The demo's ParetoUCT; only its final choice is replaced. The inherited
        ``best_action`` takes ``np.argmax`` of the children's mean reward vectors, which
        flattens them and indexes past the children (an IndexError after the search); the
        most visited child is taken instead, a pass over the root's five children."""

        def best_action(self, node):
            return max(node.children, key=lambda child: child.num_visits).action

    rng = np.random.default_rng(args.seed)
    reward = np.stack([bump_map(rng), bump_map(rng)], axis=-1).astype(np.float32)
    free = np.zeros((SIZE, SIZE), dtype=bool)
    times = []
    for _ in range(args.searches):
        planner = Timed([0, SIZE, 0, SIZE], [-0.1, 0.1], 1.0, 5, 10, 0.3, 1000, 5)
        start = time.perf_counter()
        planner.search(np.array([50.0, 50.0, 0.0]), reward, free)
        times.append(time.perf_counter() - start)
    print(f"{statistics.median(times):.4f}")


if __name__ == "__main__":
    main()
