"""Declaring a flat system (§III): the model once in sympy, and everything derived from it.

:mod:`~flatnr.system.model` (FlatModel), :mod:`~flatnr.system.derivation` (Φ derived from
the dynamics and the flat output), :mod:`~flatnr.system.chain` (the flat chain, its dynamic
extension and predictor), :mod:`~flatnr.system.controllers` (the NR laws),
:mod:`~flatnr.system.numeric` (their numeric functions), :mod:`~flatnr.system.cache` (the
cache of derived code), :mod:`~flatnr.system.references` (what a flat output tracks) and
:mod:`~flatnr.system.catalogue` (models registered by name, with their default settings).
"""

from .catalogue import get_model
from .controllers import CONTROLLERS
from .model import FlatModel
from .references import Reference, constant, get_reference, sine, spiral

__all__ = ["CONTROLLERS", "FlatModel", "Reference", "constant", "get_model", "get_reference",
           "sine", "spiral"]
