"""The closed loop offline: the sampled loop a node runs, and the continuous-time reference."""

__all__ = []
