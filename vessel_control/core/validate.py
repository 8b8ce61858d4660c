"""Argument checks shared by the core's constructors (numpy only)."""

__all__ = ["ANY", "NON_NEGATIVE", "POSITIVE", "POSITIVE_OR_INF", "Range", "as_matrix",
           "as_vector", "non_negative", "positive", "positive_definite", "positive_vector",
           "scalar", "vector_in"]

from dataclasses import dataclass
import math

import numpy as np

from vessel_control.core.errors import ParameterError, ShapeError


def as_vector(name, value, size=3):
    """
    Return ``value`` as a finite float vector of length ``size``.

    Raises
    ------
    ShapeError
        If the value does not have ``size`` elements.
    ParameterError
        If an element is NaN or infinite.

    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be numeric, got {value!r}") from exc
    if array.shape != (size,):
        raise ShapeError(f"{name} must have shape ({size},), got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ParameterError(f"{name} must be finite, got {array.tolist()}")
    return array


def as_matrix(name, value, size=3):
    """Return ``value`` as a finite ``size`` x ``size`` float matrix."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be numeric, got {value!r}") from exc
    if array.size == size * size and array.ndim == 1:
        array = array.reshape(size, size)
    if array.shape != (size, size):
        raise ShapeError(
            f"{name} must have shape ({size}, {size}) or {size * size} elements, "
            f"got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ParameterError(f"{name} must be finite")
    return array


def positive_definite(name, matrix, symmetric=True):
    """Check that ``matrix`` is positive definite (and symmetric if asked)."""
    if symmetric and not np.allclose(matrix, matrix.T, rtol=0.0, atol=1e-12):
        raise ParameterError(f"{name} must be symmetric, got {matrix.tolist()}")
    # For a non-symmetric D, positive definiteness means x^T D x > 0, which is the
    # definiteness of its symmetric part.
    smallest = np.linalg.eigvalsh(0.5 * (matrix + matrix.T)).min()
    if not smallest > 0.0:
        raise ParameterError(
            f"{name} must be positive definite, its smallest eigenvalue "
            f"(of the symmetric part) is {smallest:.6g}")
    return matrix


@dataclass(frozen=True)
class Range:
    """
    The admissible interval of a number: ``low`` to ``high``, either end open or absent.

    ``allow_inf`` admits +-inf (for "no bound" parameters). The core's constructors
    check their arguments with these, and the ROS parameter tables declare their ranges
    from the same objects, so each interval is written once.
    """

    low: float = None
    high: float = None
    low_open: bool = False
    high_open: bool = False
    allow_inf: bool = False

    def text(self):
        """Return the interval in the usual notation, e.g. ``(0, inf)`` or ``[0, 1]``."""
        low = "-inf" if self.low is None else f"{self.low:g}"
        high = "inf" if self.high is None else f"{self.high:g}"
        closed_high = (self.high is None and self.allow_inf) or (
            self.high is not None and not self.high_open)
        return (f"{'(' if self.low_open or self.low is None else '['}{low}, {high}"
                f"{']' if closed_high else ')'}")

    def as_kwargs(self):
        """Return the fields as keyword arguments (of a parameter spec)."""
        return {"low": self.low, "high": self.high, "low_open": self.low_open,
                "high_open": self.high_open, "allow_inf": self.allow_inf}

    def check(self, name, number):
        """
        Return ``number`` (a float) if it lies in the interval, else raise.

        Raises
        ------
        ParameterError
            ``"<name> must be finite, got nan"`` or ``"<name> must be in (0, inf), got 0"``.

        """
        if math.isnan(number) or (math.isinf(number) and not self.allow_inf):
            raise ParameterError(f"{name} must be finite, got {number}")
        too_low = self.low is not None and (number < self.low or
                                            (self.low_open and number == self.low))
        too_high = self.high is not None and (number > self.high or
                                              (self.high_open and number == self.high))
        if too_low or too_high:
            raise ParameterError(f"{name} must be in {self.text()}, got {number:g}")
        return number


#: Common intervals.
ANY = Range()
POSITIVE = Range(0.0, low_open=True)
NON_NEGATIVE = Range(0.0)
POSITIVE_OR_INF = Range(0.0, low_open=True, allow_inf=True)


def scalar(name, value, bounds=ANY):
    """Return ``value`` as a float within ``bounds`` (a :class:`Range`)."""
    if isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be a number, got {value!r}") from exc
    return bounds.check(name, number)


def positive(name, value):
    """Return ``value`` as a finite number > 0."""
    return scalar(name, value, POSITIVE)


def non_negative(name, value):
    """Return ``value`` as a finite number >= 0."""
    return scalar(name, value, NON_NEGATIVE)


def vector_in(name, value, bounds, size=3):
    """Return a finite vector of ``size`` elements, each within ``bounds`` (named ``name[i]``)."""
    vector = as_vector(name, value, size)
    for i, element in enumerate(vector.tolist()):
        bounds.check(f"{name}[{i}]", element)
    return vector


def positive_vector(name, value, size=3):
    """Return a finite vector whose elements are all > 0."""
    return vector_in(name, value, POSITIVE, size)
