"""vessel_control: adaptive trajectory tracking of a fully actuated surface vessel."""

__all__ = []

__version__ = "0.1.0"
