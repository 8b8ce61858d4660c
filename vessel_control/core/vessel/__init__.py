"""The vessel: its model (1)-(3), the plant integrated with a held command, as a node steps it."""

__all__ = []
