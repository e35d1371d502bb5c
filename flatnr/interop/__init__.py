"""flatnr and python-control: :mod:`~flatnr.interop.python_control` (a model as a
``control.NonlinearIOSystem``, a planned trajectory as a reference)."""

from .python_control import reference_from_trajectory, to_nlsys

__all__ = ["reference_from_trajectory", "to_nlsys"]
