"""Argument checks shared by the core's constructors (numpy only)."""

import math

import numpy as np

from vessel_control.core.errors import ParameterError, ShapeError


def as_vector(name, value, size=3):
    """Return ``value`` as a finite float vector of length ``size``.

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


def scalar(name, value, low=None, high=None, low_open=False, high_open=False):
    """Return ``value`` as a finite float within the given bounds."""
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(number):
        raise ParameterError(f"{name} must be finite, got {number}")
    if low is not None and (number < low or (low_open and number == low)):
        bracket = "(" if low_open else "["
        raise ParameterError(
            f"{name} must be in {bracket}{low}, {high if high is not None else 'inf'}"
            f"{')' if high_open or high is None else ']'}, got {number}")
    if high is not None and (number > high or (high_open and number == high)):
        raise ParameterError(
            f"{name} must be at most {high}{' (exclusive)' if high_open else ''}, got {number}")
    return number


def positive(name, value):
    """A finite number > 0."""
    return scalar(name, value, low=0.0, low_open=True)


def non_negative(name, value):
    """A finite number >= 0."""
    return scalar(name, value, low=0.0)


def positive_vector(name, value, size=3, allow_zero=False):
    """A finite vector whose elements are all > 0 (or >= 0)."""
    vector = as_vector(name, value, size)
    bad = vector < 0.0 if allow_zero else vector <= 0.0
    if np.any(bad):
        relation = ">= 0" if allow_zero else "> 0"
        raise ParameterError(f"{name} must have every element {relation}, got {vector.tolist()}")
    return vector
