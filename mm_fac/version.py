"""The package version (read by pyproject and written into every trajectory file)."""

__version__ = "0.2.0"
