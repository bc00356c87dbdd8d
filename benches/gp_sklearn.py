#!/usr/bin/env python3
"""Peer timing for the pmcts-gp benchmarks: scikit-learn's GaussianProcessRegressor on the
same data as `benches/benches/gp.rs` (group `gp_fit_predict`).

Not part of CI. Run it pinned to one core, with BLAS single-threaded:

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 \
        taskset -c 0 python3 benches/gp_sklearn.py [--sizes 500,1000,2000,5000] [--repeats 5]

The data comes from one deterministic formula, written out in both files (keep them in step):

- training input i (i = 0..n-1), with a1 = 1/g, a2 = 1/g^2, g = 1.32471795724474602596
  (the plastic number; the R2 low-discrepancy sequence):
  x = 10 * frac(0.5 + a1 * (i + 1)),  y = 10 * frac(0.5 + a2 * (i + 1))
- training target: sin(0.7 x) cos(0.5 y) + 0.5 exp(-((x - 6)^2 + (y - 4)^2) / 4)
  + 0.05 sin(97 (i + 1))
- test points: the 30 x 30 grid of cell centres ((c + 0.5) / 3, (r + 0.5) / 3), r, c = 0..29
- kernel: 1.0 * RBF(length_scale = 1.5) + WhiteKernel(0.01), hyperparameters fixed
  (optimizer=None); predict returns the mean and the standard deviation.

The figure is the median wall time of `fit` followed by `predict(return_std=True)`.
"""

import argparse
import math
import os
import statistics
import sys
import time

PLASTIC = 1.32471795724474602596
SIGNAL_VARIANCE = 1.0
LENGTH_SCALE = 1.5
NOISE_VARIANCE = 0.01
GRID_SIDE = 30


def training_data(n):
    a1 = 1.0 / PLASTIC
    a2 = 1.0 / (PLASTIC * PLASTIC)
    xs, ys = [], []
    for i in range(n):
        x = 10.0 * ((0.5 + a1 * (i + 1)) % 1.0)
        y = 10.0 * ((0.5 + a2 * (i + 1)) % 1.0)
        xs.append([x, y])
        ys.append(
            math.sin(0.7 * x) * math.cos(0.5 * y)
            + 0.5 * math.exp(-((x - 6.0) ** 2 + (y - 4.0) ** 2) / 4.0)
            + 0.05 * math.sin(97.0 * (i + 1))
        )
    return xs, ys


def grid_points():
    return [
        [(c + 0.5) / 3.0, (r + 0.5) / 3.0] for r in range(GRID_SIDE) for c in range(GRID_SIDE)
    ]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="500,1000,2000,5000")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    try:
        import numpy as np
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
        import sklearn
    except ImportError as error:
        print(f"scikit-learn is not installed ({error}); nothing to compare", file=sys.stderr)
        return 0
    try:
        from threadpoolctl import threadpool_info

        blas = [(p.get("internal_api"), p.get("num_threads"), p.get("architecture"))
                for p in threadpool_info()]
    except ImportError:
        blas = "threadpoolctl not installed"
    print(f"numpy {np.__version__}, scikit-learn {sklearn.__version__}, BLAS {blas}")
    print(f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}, "
          f"affinity={sorted(os.sched_getaffinity(0))}")
    test = np.array(grid_points())
    for n in [int(s) for s in args.sizes.split(",")]:
        x, y = training_data(n)
        x = np.array(x)
        y = np.array(y)
        kernel = ConstantKernel(SIGNAL_VARIANCE, "fixed") * RBF(LENGTH_SCALE, "fixed") + \
            WhiteKernel(NOISE_VARIANCE, "fixed")
        times = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            model = GaussianProcessRegressor(kernel, optimizer=None, normalize_y=False)
            model.fit(x, y)
            mean, std = model.predict(test, return_std=True)
            times.append(time.perf_counter() - start)
        print(f"sklearn fit+predict n={n:5d} m={len(test)}: median {statistics.median(times)*1e3:9.2f} ms"
              f" (min {min(times)*1e3:9.2f} ms, {args.repeats} runs)"
              f"  checksum mean[0]={mean[0]:.12f} std[0]={std[0]:.12f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
