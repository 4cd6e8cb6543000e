"""Exceptions and input checks shared by the railenv packages (``railenv``, ``estimators``,
``experiments``).

One hierarchy: every error the packages raise on purpose is a :class:`RailenvError`, and also a
builtin :class:`ValueError` or :class:`TypeError`, so callers can catch ours or the builtin one::

    RailenvError
    ├── RailenvValueError (ValueError)   a value outside what a model or estimator allows
    │   └── EstimatorValueError          an estimator cannot use its input (estimators.errors)
    └── RailenvTypeError (TypeError)     a parameter of the wrong type

Every check names the parameter, shows the offending value and says what is allowed.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable

import numpy as np


class RailenvError(Exception):
    """Base of every error railenv, estimators and experiments raise on purpose."""


class RailenvValueError(RailenvError, ValueError):
    """A parameter has a value outside what the model or estimator allows."""


class RailenvTypeError(RailenvError, TypeError):
    """A parameter has the wrong type."""


def check_finite(name: str, value: float) -> float:
    """Return ``value`` as float, or raise if it is not a finite real number."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise RailenvTypeError(f"{name}={value!r} must be a real number") from None
    if not math.isfinite(number):
        raise RailenvValueError(f"{name}={value!r} must be finite (not NaN or inf)")
    return number


def check_positive(name: str, value: float) -> float:
    """Return ``value`` as float, or raise unless it is finite and > 0."""
    number = check_finite(name, value)
    if number <= 0.0:
        raise RailenvValueError(f"{name}={value!r} must be > 0")
    return number


def check_nonnegative(name: str, value: float) -> float:
    """Return ``value`` as float, or raise unless it is finite and >= 0."""
    number = check_finite(name, value)
    if number < 0.0:
        raise RailenvValueError(f"{name}={value!r} must be >= 0")
    return number


def check_in_range(name: str, value: object, low: float, high: float, *,
                   integer: bool = False) -> float | int:
    """``value`` as a float (an int with ``integer``) within [low, high], or raise naming the
    parameter, the value and the range."""
    kind = "an integer" if integer else "a number"
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise RailenvTypeError(f"{name}={value!r} must be {kind} in [{low}, {high}]")
    if integer and not (isinstance(value, int | np.integer) or float(value).is_integer()):
        raise RailenvTypeError(f"{name}={value!r} must be {kind} in [{low}, {high}]")
    number = int(value) if integer else float(value)
    if not (math.isfinite(float(number)) and low <= number <= high):
        raise RailenvValueError(f"{name}={value!r} must be {kind} in [{low}, {high}]")
    return number


def check_choice(name: str, value: object, allowed: Iterable[object]) -> object:
    """Return ``value`` if it is one of ``allowed``, else raise listing the allowed values."""
    allowed = tuple(allowed)
    try:
        found = any(value == a and type(value) is not bool for a in allowed)
    except (TypeError, ValueError):  # arrays and other values without a plain ==
        found = False
    if not found:
        raise RailenvValueError(f"{name}={value!r} is not allowed; choose one of {allowed}")
    return value


def check_known_names(kind: str, names: Iterable[str], valid: Iterable[str]) -> None:
    """Raise if any of ``names`` is not in ``valid``, suggesting close matches.

    Parameters
    ----------
    kind : str
        What the names are, used in the message (e.g. ``"override"``).
    names, valid : iterable of str
        The names given and the names allowed.
    """
    valid = list(valid)
    unknown = [n for n in names if n not in valid]
    if not unknown:
        return
    hints = []
    for n in unknown:
        close = difflib.get_close_matches(n, valid, n=3)
        hint = f" (did you mean {', '.join(map(repr, close))}?)" if close else ""
        hints.append(f"{n!r}{hint}")
    raise RailenvValueError(
        f"unknown {kind} {', '.join(hints)}; valid names are: {', '.join(valid)}"
    )


def as_finite_array(name: str, value: object, *, ndim: int | None = None,
                    dtype: type = float) -> np.ndarray:
    """Convert to an array of ``dtype`` and check it is finite with ``ndim`` dimensions."""
    try:
        raw = np.asarray(value)
        if np.iscomplexobj(raw) and not np.issubdtype(np.dtype(dtype), np.complexfloating):
            raise RailenvTypeError(
                f"{name} is complex ({raw.dtype}); real numbers are expected")
        array = np.asarray(raw, dtype=dtype)
    except (TypeError, ValueError) as error:
        if isinstance(error, RailenvError):
            raise
        raise RailenvTypeError(f"{name} must be array-like of numbers, got {value!r}") from None
    if ndim is not None and array.ndim != ndim:
        raise RailenvValueError(
            f"{name} must have {ndim} dimension(s), got shape {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise RailenvValueError(f"{name} contains NaN or inf values")
    return array


def check_dataclass_keys(cls, values: dict) -> dict:
    """Return ``values`` if every key is a field of the dataclass ``cls``; otherwise raise,
    naming the unknown keys (with close matches) and listing the valid ones."""
    from dataclasses import fields

    if not isinstance(values, dict):
        raise RailenvTypeError(f"{cls.__name__} values must be a dict, got {type(values).__name__}")
    names = [f.name for f in fields(cls)]
    unknown = [k for k in values if k not in names]
    if unknown:
        hints = []
        for k in unknown:
            close = difflib.get_close_matches(str(k), names, n=2, cutoff=0.5)
            hints.append(f"{k!r}" + (f" (did you mean {', '.join(close)}?)" if close else ""))
        raise RailenvValueError(f"unknown {cls.__name__} key(s) {'; '.join(hints)}; valid keys: "
                                f"{', '.join(names)}")
    return values


def file_error(path, error: Exception) -> RailenvError:
    """Our error for a damaged or foreign file: the file's name, then what is wrong (the
    message of ``error``, prefixed with the file unless it already names it); a TypeError
    stays a :class:`RailenvTypeError`, anything else becomes a :class:`RailenvValueError`."""
    message = str(error) or type(error).__name__
    if str(path) not in message:
        message = f"{path}: {message}"
    return RailenvTypeError(message) if isinstance(error, TypeError) else \
        RailenvValueError(message)
