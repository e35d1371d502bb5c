"""The command line: ``python -m flatnr`` (``flatnr``), :func:`main`."""

from .main import main

__all__ = ["main"]
