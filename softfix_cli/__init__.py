"""softfix: escape energies of soft fixtures (energy-bounded cages) from simulated manipulation.

The Python API mirrors the command line: `simulate_scene`, `analyze_run`, `write_report`.
"""

__version__ = "0.3.12"
