"""
Parameters: each node's parameter table, its validated settings and their core objects.

Also the shared schema and parameters-file handling. Imports the core only.
"""

__all__ = []
