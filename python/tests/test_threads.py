"""The GIL is released in long calls; concurrent predictions are sound, and threads sharing a
Planner take turns."""

import threading
import time

import numpy as np

from pmcts import GaussianProcess, Planner


def field_data(n, seed):
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 10.0, size=(n, 2))
    y = np.sin(x[:, 0]) + np.cos(x[:, 1]) + 0.1 * rng.standard_normal(n)
    return x, y


def test_concurrent_predictions_match_serial_ones():
    x, y = field_data(400, 0)
    gp = GaussianProcess("matern52", 1.0, 1.5, 0.01).fit(x, y)
    tests = [np.random.default_rng(seed).uniform(0.0, 10.0, size=(1500, 2)) for seed in (1, 2)]
    serial = [gp.predict(t, return_std=True) for t in tests]
    results = {}
    barrier = threading.Barrier(2)

    def worker(index):
        barrier.wait()
        results[index] = [gp.predict(tests[index], return_std=True) for _ in range(3)]

    threads = [threading.Thread(target=worker, args=(i,)) for i in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for index in range(2):
        for mean, std in results[index]:
            np.testing.assert_array_equal(mean, serial[index][0])
            np.testing.assert_array_equal(std, serial[index][1])


def test_other_threads_run_during_a_fit():
    # The main thread stamps the clock in a loop while a worker runs a long fit. If the fit held
    # the GIL, the loop would stall for the whole fit and leave a gap as long as the fit.
    x, y = field_data(1500, 3)
    gp = GaussianProcess("rbf", 1.0, 1.5, 0.01)
    go = threading.Event()
    durations = []

    def fit():
        go.wait()
        start = time.perf_counter()
        gp.fit(x, y)
        durations.append(time.perf_counter() - start)

    thread = threading.Thread(target=fit)
    thread.start()
    stamps = [time.perf_counter()]
    go.set()
    while thread.is_alive():
        stamps.append(time.perf_counter())
    thread.join()
    (duration,) = durations
    longest_gap = float(np.max(np.diff(stamps))) if len(stamps) > 1 else duration
    assert gp.n_samples == 1500
    # The GIL switch interval is 5 ms; this fit takes over 100 ms on a current core.
    assert longest_gap < max(0.5 * duration, 0.03), (longest_gap, duration)


START = (1000.0, 1000.0, 0.8)


def test_other_threads_run_during_a_plan():
    planner = Planner(mission={"search": {"iterations": 20}})
    go = threading.Event()
    durations = []

    def plan():
        go.wait()
        start = time.perf_counter()
        planner.plan(START, iterations=10**9, time_limit=0.3)
        durations.append(time.perf_counter() - start)

    thread = threading.Thread(target=plan)
    thread.start()
    stamps = [time.perf_counter()]
    go.set()
    while thread.is_alive():
        stamps.append(time.perf_counter())
    thread.join()
    (duration,) = durations
    longest_gap = float(np.max(np.diff(stamps))) if len(stamps) > 1 else duration
    assert duration >= 0.3
    assert longest_gap < max(0.5 * duration, 0.03), (longest_gap, duration)


def test_threads_sharing_a_planner_take_turns():
    planner = Planner(mission={"search": {"iterations": 30}})
    errors = []
    barrier = threading.Barrier(3)

    def loop():
        try:
            barrier.wait()
            pose = START
            for _ in range(3):
                plan = planner.plan(pose)
                points = plan.waypoints[:, :2]
                planner.observe(points, np.sin(points[:, 0] / 2000.0))
                planner.estimate(shape=(20, 20))
                pose = plan.path_end
        except Exception as error:  # pragma: no cover - reported below
            errors.append(error)

    threads = [threading.Thread(target=loop) for _ in range(2)]
    for thread in threads:
        thread.start()
    barrier.wait()
    while any(thread.is_alive() for thread in threads):
        # Reads from a third thread meanwhile (they wait for their turn too).
        assert planner.n_samples >= 0 and planner.samples.shape[1] == 3
        time.sleep(0.001)
    for thread in threads:
        thread.join()
    assert errors == []
    assert planner.n_decisions == 6
