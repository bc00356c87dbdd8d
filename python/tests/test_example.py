"""The example of the repository's examples/python runs (with a small budget)."""

import pathlib
import subprocess
import sys

EXAMPLE = pathlib.Path(__file__).resolve().parents[2] / "examples" / "python" / "closed_loop.py"


def test_the_closed_loop_example_runs(tmp_path):
    result = subprocess.run(
        [sys.executable, str(EXAMPLE), "--decisions", "5", "--iterations", "40",
         "--plot", str(tmp_path / "loop.png")],
        cwd=tmp_path, capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, result.stderr
    assert "decision   4: primitive" in result.stdout
    assert "RMSE of the estimate on a 60 x 60 grid" in result.stdout
    # The figure (matplotlib is a test dependency): a PNG file.
    assert "figure written to" in result.stdout, result.stdout
    assert (tmp_path / "loop.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


TEAM_EXAMPLE = EXAMPLE.with_name("two_robots.py")


def test_the_two_robot_example_runs(tmp_path):
    result = subprocess.run(
        [sys.executable, str(TEAM_EXAMPLE), "--decisions", "4", "--iterations", "40"],
        cwd=tmp_path, capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, result.stderr
    lines = [line for line in result.stdout.splitlines() if line.startswith("robot ")]
    assert len(lines) == 2, result.stdout
    assert all("own samples" in line and "map RMSE" in line for line in lines)
