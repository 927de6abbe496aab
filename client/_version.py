"""The client's version (kept equal to the project's version in pyproject.toml)."""

__version__ = "0.1.0"
