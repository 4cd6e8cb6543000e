"""Exceptions of the estimators package (ValueError/TypeError subclasses) and small checks."""

from __future__ import annotations


class EstimatorValueError(ValueError):
    """A parameter or input has a value the estimator cannot use."""


def check_choice(name: str, value: object, allowed) -> object:
    """Return ``value`` if it is one of ``allowed``, else raise listing the allowed values."""
    allowed = tuple(allowed)
    if value not in allowed:
        raise EstimatorValueError(f"{name}={value!r} is not allowed; choose one of {allowed}")
    return value


def check_observation(observation, n_channels: int, model):
    """The observation matrix C (y = C q) as floats, shape (n_channels, model.n_dof), or raise
    naming the shape found."""
    import numpy as np

    c = np.asarray(observation, dtype=float)
    if c.shape != (n_channels, model.n_dof):
        raise EstimatorValueError(
            f"observation has shape {c.shape}; expected (n_channels, n_dof) = "
            f"{(n_channels, model.n_dof)}")
    return c
