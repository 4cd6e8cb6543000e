"""The estimators' exception (part of the one hierarchy of :mod:`railenv.errors`) and the
observation-matrix check shared by the model-based estimators."""

from __future__ import annotations

import numpy as np

from railenv.errors import RailenvValueError


class EstimatorValueError(RailenvValueError):
    """A parameter or input has a value the estimator cannot use (a ValueError)."""


def check_observation(observation, n_channels: int, vehicle) -> np.ndarray:
    """The observation matrix C (y = C q) as floats, shape (n_channels, vehicle.n_dof), or
    raise naming the shape found."""
    c = np.asarray(observation, dtype=float)
    if c.shape != (n_channels, vehicle.n_dof):
        raise EstimatorValueError(
            f"observation has shape {c.shape}; expected (n_channels, n_dof) = "
            f"{(n_channels, vehicle.n_dof)}")
    return c
