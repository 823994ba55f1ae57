"""Measured BRDF tables: angle grids, file I/O, interpolation, materials, analytic models,
the bundled library (``data/``) and importers of foreign BRDF files."""
