"""Parameters: each node's parameter table, its validated settings and the core objects
they build, the shared schema, and parameters-file handling. Imports the core only."""
