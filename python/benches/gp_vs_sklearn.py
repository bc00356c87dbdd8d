#!/usr/bin/env python3
"""pmcts.GaussianProcess against scikit-learn's GaussianProcessRegressor, fit + predict.

Both models get the same data in the same run: the training set of ``benches/gp_sklearn.py``
(the R2 low-discrepancy sequence on [0, 10]^2 and its smooth target; keep the two in step) for n
in 500, 1000, 2000, and 2,000 prediction points (the 40 x 50 grid of cell centres on [0, 10]^2).
The kernel is ``1.0 * RBF(1.5) + WhiteKernel(0.01)`` with fixed hyperparameters
(``optimizer=None``), which pmcts gets as ``GaussianProcess("rbf", 1.0, 1.5, 0.01 + 1e-10)``:
scikit-learn adds ``alpha = 1e-10`` to the training diagonal, so pmcts gets it as extra noise.
One timing is ``fit`` followed by ``predict(return_std=True)`` (pmcts: ``include_noise=True``,
the observation std scikit-learn reports; it carries alpha too, about 5e-10 more); the means
and the standard deviations must agree to 1e-6 before a time is reported.

Not part of CI. Needs scikit-learn (``pip install "./python[bench]"``). For figures comparable
with ``docs/performance.md``, pin one core and single-threaded BLAS:

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 \\
        taskset -c 0 python python/benches/gp_vs_sklearn.py [--sizes 500,1000,2000] [--repeats 5]

It prints the versions, the BLAS scikit-learn's NumPy uses, the CPU, and a Markdown table of
median wall times.
"""

import argparse
import os
import platform
import statistics
import sys
import time

import numpy as np

import pmcts

PLASTIC = 1.32471795724474602596
SIGNAL_VARIANCE = 1.0
LENGTH_SCALE = 1.5
NOISE_VARIANCE = 0.01
SKLEARN_ALPHA = 1e-10
N_TEST = 2000


def training_data(n):
    """The R2 sequence and target of benches/gp_sklearn.py (its formula, vectorised)."""
    i = np.arange(1, n + 1, dtype=float)
    x = 10.0 * np.mod(0.5 + i / PLASTIC, 1.0)
    y = 10.0 * np.mod(0.5 + i / (PLASTIC * PLASTIC), 1.0)
    target = (np.sin(0.7 * x) * np.cos(0.5 * y)
              + 0.5 * np.exp(-((x - 6.0) ** 2 + (y - 4.0) ** 2) / 4.0)
              + 0.05 * np.sin(97.0 * i))
    return np.column_stack([x, y]), target


def test_points():
    """2,000 points: the centres of a 40 x 50 grid of cells on [0, 10]^2."""
    columns, rows = 40, 50
    cx = (np.arange(columns) + 0.5) * 10.0 / columns
    cy = (np.arange(rows) + 0.5) * 10.0 / rows
    grid = np.stack(np.meshgrid(cx, cy), axis=-1).reshape(-1, 2)
    assert len(grid) == N_TEST
    return grid


def cpu_model():
    try:
        with open("/proc/cpuinfo") as file:
            for line in file:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def blas_info():
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return "threadpoolctl not installed"
    return [(p.get("internal_api"), p.get("num_threads"), p.get("architecture"))
            for p in threadpool_info()]


def median_time(function, repeats):
    times = []
    result = None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return statistics.median(times), min(times), result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="500,1000,2000")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    try:
        import sklearn
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
    except ImportError as error:
        print(f"scikit-learn is not installed ({error}); nothing to compare", file=sys.stderr)
        return 1
    print(f"pmcts {pmcts.__version__}, numpy {np.__version__}, scikit-learn {sklearn.__version__}, "
          f"Python {platform.python_version()}")
    print(f"CPU: {cpu_model()}; BLAS {blas_info()}")
    print(f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}, "
          f"affinity={sorted(os.sched_getaffinity(0))}")
    x_test = test_points()
    rows = []
    for n in [int(s) for s in args.sizes.split(",")]:
        x, y = training_data(n)

        def run_pmcts():
            gp = pmcts.GaussianProcess("rbf", SIGNAL_VARIANCE, LENGTH_SCALE,
                                       NOISE_VARIANCE + SKLEARN_ALPHA)
            return gp.fit(x, y).predict(x_test, return_std=True, include_noise=True)

        def run_sklearn():
            kernel = (ConstantKernel(SIGNAL_VARIANCE, "fixed") * RBF(LENGTH_SCALE, "fixed")
                      + WhiteKernel(NOISE_VARIANCE, "fixed"))
            model = GaussianProcessRegressor(kernel, optimizer=None, normalize_y=False,
                                             alpha=SKLEARN_ALPHA)
            return model.fit(x, y).predict(x_test, return_std=True)

        ours, ours_min, (mean, std) = median_time(run_pmcts, args.repeats)
        theirs, theirs_min, (sk_mean, sk_std) = median_time(run_sklearn, args.repeats)
        mean_error = float(np.max(np.abs(mean - sk_mean)))
        std_error = float(np.max(np.abs(std - sk_std)))
        if not (mean_error < 1e-6 and std_error < 1e-6):
            print(f"n={n}: the models disagree: max |mean diff| {mean_error:.3e}, "
                  f"max |std diff| {std_error:.3e}", file=sys.stderr)
            return 1
        rows.append((n, ours, ours_min, theirs, theirs_min, mean_error, std_error))
        print(f"n={n}: pmcts {ours * 1e3:.1f} ms, scikit-learn {theirs * 1e3:.1f} ms", flush=True)
    print()
    print(f"fit + predict(return_std=True) at {N_TEST} points, median of {args.repeats} runs "
          "(min in brackets)")
    print()
    print("| n | pmcts | scikit-learn | speed-up | max mean diff | max std diff |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n, ours, ours_min, theirs, theirs_min, mean_error, std_error in rows:
        print(f"| {n} | {ours * 1e3:.1f} ms ({ours_min * 1e3:.1f}) "
              f"| {theirs * 1e3:.1f} ms ({theirs_min * 1e3:.1f}) | {theirs / ours:.2f}x "
              f"| {mean_error:.1e} | {std_error:.1e} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
