"""The harness's version: the package's ``__version__`` and the stamp on every cache."""

__version__ = "0.1.0"
