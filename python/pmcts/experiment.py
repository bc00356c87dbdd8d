"""The experiment harness (``pmcts_experiment``): :func:`run_experiment` runs an experiment file
(a built-in one such as ``"synthetic"``, or any TOML file) as ``cargo xtask experiment`` does and
returns its output directory and the rows of its ``summary.csv``."""

from ._pmcts import experiment as _native

run_experiment = _native.run_experiment

__all__ = ["run_experiment"]
