"""The softfix version, recorded in every table's metadata and in every task's key (a bottom
module: the stages read it without importing the package's public API)."""

__version__ = "0.3.12"
