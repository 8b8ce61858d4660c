"""
Exceptions raised at the boundary of the numerical core.

Every error names the parameter or field that is wrong, so that a node can turn
it into a rejected parameter (``SetParametersResult(successful=False)``) or a
logged, counted and dropped message.
"""

__all__ = ["ParameterError", "ShapeError", "VesselControlError"]


class VesselControlError(ValueError):
    """Base class of the package's domain errors (a ``ValueError``)."""


class ParameterError(VesselControlError):
    """A parameter has the wrong shape, a non-finite value or is out of range."""


class ShapeError(ParameterError):
    """An array argument has the wrong shape."""
