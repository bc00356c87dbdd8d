"""Gaussian-process regression (``pmcts_gp``): :class:`GaussianProcess`."""

from ._pmcts import gp as _native

GaussianProcess = _native.GaussianProcess

__all__ = ["GaussianProcess"]
