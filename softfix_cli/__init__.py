"""softfix: escape energies of soft fixtures (energy-bounded cages) from simulated manipulation.

The Python API mirrors the command line: `simulate_scene`, `analyze_run`, `write_report`.
"""

from .version import __version__

__all__ = ["__version__"]
