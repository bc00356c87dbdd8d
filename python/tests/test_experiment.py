"""pmcts.run_experiment: a built-in experiment and a file of one's own, and bad input."""

import math
import pathlib
import re

import pytest

import pmcts
from pmcts import run_experiment
from pmcts.experiment import run_experiment as run_experiment_again

COLUMNS = ["planner", "seed", "samples", "rmse", "mae", "hotspot_rmse", "hotspot_mae",
           "hotspot_fraction"]


def raises(kind, *fragments):
    pattern = "".join(f"(?=.*{re.escape(f)})" for f in fragments)
    return pytest.raises(kind, match=re.compile(pattern, re.IGNORECASE | re.DOTALL))


def test_the_synthetic_experiment_runs(tmp_path):
    path, rows = run_experiment("synthetic", out_dir=tmp_path, quick=True, seeds=1, samples=20,
                                jobs=2)
    assert isinstance(path, pathlib.Path) and path == tmp_path / "synthetic"
    assert (path / "summary.csv").is_file() and (path / "report.md").is_file()
    assert (path / "manifest.json").is_file()
    assert {row["planner"] for row in rows} == {"information_mcts", "ucb_mcts", "pareto_mcts"}
    for row in rows:
        assert list(row) == COLUMNS
        assert row["seed"] == 0 and isinstance(row["samples"], int) and row["samples"] <= 20
        assert all(isinstance(row[name], float) for name in COLUMNS[3:])
        assert math.isfinite(row["rmse"]) and row["rmse"] >= 0.0
        assert 0.0 <= row["hotspot_fraction"] <= 1.0
    # The rows are summary.csv's.
    lines = (path / "summary.csv").read_text().splitlines()
    assert lines[0] == ",".join(COLUMNS) and len(lines) == len(rows) + 1
    # A second run finds every trial stored and gives the same rows.
    again_path, again = run_experiment_again("synthetic", out_dir=tmp_path, quick=True, seeds=1,
                                             samples=20)
    assert again_path == path and again == rows
    assert pmcts.run_experiment is run_experiment_again


def test_an_experiment_file_of_ones_own(tmp_path):
    config = tmp_path / "tiny.toml"
    config.write_text(
        '[experiment]\nname = "tiny"\nseeds = 2\nsummary_every = 10\n'
        "[world]\nplanning_rows = 12\nplanning_cols = 12\n"
        "[mission]\nsample_budget = 15\n[mission.search]\niterations = 30\n"
        '[[planners]]\nkind = "lawnmower"\n'
        '[[planners]]\nkind = "pareto_mcts"\nname = "pareto"\n'
    )
    for given in [config, str(config)]:
        path, rows = run_experiment(given, out_dir=tmp_path / "out")
        assert path == tmp_path / "out" / "tiny"
        assert {(row["planner"], row["seed"]) for row in rows} == {
            ("lawnmower", 0), ("lawnmower", 1), ("pareto", 0), ("pareto", 1)}
        assert all(math.isfinite(row["rmse"]) for row in rows)


def test_run_experiment_bad_input(tmp_path):
    with raises(ValueError, "unknown experiment `synthetics`", "synthetic", "real"):
        run_experiment("synthetics", out_dir=tmp_path)
    with raises(ValueError, "study", "[study]", "cargo xtask experiment"):
        run_experiment("study", out_dir=tmp_path)
    with raises(FileNotFoundError, "missing.toml"):
        run_experiment(tmp_path / "missing.toml", out_dir=tmp_path)
    with raises(FileNotFoundError, "experiments", "root="):
        run_experiment("synthetic", out_dir=tmp_path, root=tmp_path)
    for name in ["seeds", "samples", "jobs"]:
        with raises(ValueError, name, ">= 1", "0"):
            run_experiment("synthetic", out_dir=tmp_path, **{name: 0})
    bad = tmp_path / "bad.toml"
    bad.write_text('[experiment]\nname = "bad"\n[mission]\nsample_budgett = 5\n')
    with raises(ValueError, "bad.toml", "sample_budgett"):
        run_experiment(bad, out_dir=tmp_path)
    bad.write_text('[experiment]\nname = "bad"\n[mission]\nsample_budget = 0\n')
    with raises(ValueError, "mission.sample_budget"):
        run_experiment(bad, out_dir=tmp_path)
    bad.write_text("[experiment\n")
    with raises(ValueError, "bad.toml"):
        run_experiment(bad, out_dir=tmp_path)
    with pytest.raises(TypeError):
        run_experiment(3, out_dir=tmp_path)
    assert not (tmp_path / "synthetic").exists()

