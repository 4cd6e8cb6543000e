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
    try:
        c = np.asarray(observation, dtype=float)
    except (TypeError, ValueError):
        raise EstimatorValueError(
            f"observation must be a real matrix (n_channels, n_dof), got {observation!r}"
        ) from None
    if c.shape != (n_channels, vehicle.n_dof):
        raise EstimatorValueError(
            f"observation has shape {c.shape}; expected (n_channels, n_dof) = "
            f"{(n_channels, vehicle.n_dof)}")
    if not np.all(np.isfinite(c)):
        raise EstimatorValueError("observation contains NaN or inf")
    return c


def check_rail_observation(rail_observation, n_channels: int, vehicle) -> np.ndarray:
    """E (y = C q + E r) as floats, shape (n_channels, vehicle.n_contacts); zeros if None."""
    if rail_observation is None:
        return np.zeros((n_channels, vehicle.n_contacts))
    try:
        e = np.asarray(rail_observation, dtype=float)
    except (TypeError, ValueError):
        raise EstimatorValueError(
            f"rail_observation must be a real matrix (n_channels, n_contacts), got "
            f"{rail_observation!r}") from None
    if e.shape != (n_channels, vehicle.n_contacts) or not np.all(np.isfinite(e)):
        raise EstimatorValueError(
            f"rail_observation has shape {e.shape}; expected a finite (n_channels, "
            f"n_contacts) = {(n_channels, vehicle.n_contacts)} matrix")
    return e
