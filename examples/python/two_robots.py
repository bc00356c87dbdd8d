#!/usr/bin/env python3
"""Two robots, one field: each runs its own pmcts.Planner, and they tell each other their plans
and samples over a link that loses some messages and delivers the rest one decision late.

Each robot joins the team (`join_team`), announces every plan (`announce`), and hands the
messages it receives to its planner: a teammate's plan (`teammate_plan`), which makes it plan
away from where the teammate is about to sample, and a teammate's samples
(`observe_teammate`). Neither waits for the other: a lost or late message only means a robot
plans with less. At the end the script prints how many samples each robot took, how many of
them fell within 300 m of the other's, and the RMSE of each robot's map against the field.

    pip install ./python                          # from the repository root
    python examples/python/two_robots.py          # 20 decisions each, 300 iterations
    python examples/python/two_robots.py --decisions 4 --iterations 40 --loss 0.5
"""

import argparse
import random

import numpy as np

import pmcts


def field(x, y):
    """The unknown field: two hotspots on a weak east-west trend."""
    hotspot = np.exp(-((x - 7000.0) ** 2 + (y - 7500.0) ** 2) / (2 * 1200.0**2))
    second = 0.7 * np.exp(-((x - 2500.0) ** 2 + (y - 5500.0) ** 2) / (2 * 900.0**2))
    return hotspot + second + 0.1 * x / 10_000.0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=20, help="decisions per robot")
    parser.add_argument("--iterations", type=int, default=300, help="search iterations")
    parser.add_argument("--loss", type=float, default=0.2, help="probability a message is lost")
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()

    link = random.Random(args.seed)  # the radio's losses, seeded like everything else
    rng = np.random.default_rng(args.seed)
    mission = {"search": {"iterations": args.iterations}}
    robots = [pmcts.Planner(mission=mission, seed=args.seed + i) for i in range(2)]
    for identity, planner in enumerate(robots):
        planner.join_team(identity)
    poses = [(1000.0, 1000.0, 0.8), (9000.0, 1000.0, 2.3)]
    inbox = [[], []]  # messages in flight to each robot, delivered at its next decision
    taken = [[], []]
    for _ in range(args.decisions):
        for me, planner in enumerate(robots):
            for kind, message in inbox[me]:
                if kind == "plan":
                    planner.teammate_plan(message["robot"], message["decision"], message["points"])
                else:
                    planner.observe_teammate(*message)
            inbox[me] = []
            plan = planner.plan(poses[me])
            announcement = planner.announce(plan)
            points = plan.waypoints[:, :2]
            values = field(points[:, 0], points[:, 1]) + rng.normal(0.0, 0.02, len(points))
            planner.observe(points, values)
            taken[me].extend(map(tuple, points))
            poses[me] = plan.path_end
            other = 1 - me
            for message in [("plan", announcement),
                            ("samples", (me, announcement["decision"], points, values))]:
                if link.random() >= args.loss:
                    inbox[other].append(message)

    xs, ys = np.meshgrid(np.linspace(167, 9833, 30), np.linspace(167, 9833, 30))
    truth = field(xs, ys)
    for me, planner in enumerate(robots):
        mine, theirs = np.array(taken[me]), np.array(taken[1 - me])
        near = np.min(np.linalg.norm(mine[:, None, :] - theirs[None, :, :], axis=2), axis=1)
        rmse = float(np.sqrt(np.mean((planner.estimate() - truth) ** 2)))
        print(
            f"robot {me}: {planner.n_own_samples} own samples, {planner.n_samples} in its model, "
            f"{int(np.sum(near < 300.0))} within 300 m of the other's, map RMSE {rmse:.4f}"
        )


if __name__ == "__main__":
    main()
