"""The ``vessel_control`` command line: run, reproduce, analyze, recover, and the figures."""

__all__ = []
