"""The import paths flatnr's modules had before the package was laid out like the book.

Each old path is a thin alias: ``import flatnr.linear`` gives the module
:mod:`flatnr.theory.linear` itself (the same object, so its private names, monkeypatching
and pickling behave as before), and ``flatnr.linear`` is that module as an attribute of the
package. A path below a moved package (``flatnr.baselines.mpc``) follows its package.

Written by hand: the import system offers aliasing only through a finder like this one.
"""

import importlib
import importlib.abc
import importlib.util
import sys

MOVED = {
    "linear": "flatnr.theory.linear",
    "routh": "flatnr.theory.routh",
    "delay": "flatnr.theory.delay",
    "chain_limits": "flatnr.theory.chain_limits",
    "tracking_error": "flatnr.theory.tracking_error",
    "cache": "flatnr.system.cache",
    "numeric": "flatnr.system.numeric",
    "chain": "flatnr.system.chain",
    "derivation": "flatnr.system.derivation",
    "controllers": "flatnr.system.controllers",
    "model": "flatnr.system.model",
    "references": "flatnr.system.references",
    "plants": "flatnr.conditions.plants",
    "barriers": "flatnr.conditions.barriers",
    "kernels": "flatnr.simulation.kernels",
    "batch": "flatnr.simulation.batch",
    "montecarlo": "flatnr.simulation.montecarlo",
    "unicycle": "flatnr.models.unicycle",
    "bicycle": "flatnr.models.bicycle",
    "kinematic_bicycle": "flatnr.models.kinematic_bicycle",
    "kincar": "flatnr.models.kincar",
    "pvtol": "flatnr.models.pvtol",
    "trailer": "flatnr.models.trailer",
    "commonroad": "flatnr.models.commonroad",
    "figures": "flatnr.paper.figures",
    "bench": "flatnr.paper.benchmark",
    "safety": "flatnr.paper.safety",
    "control_systems": "flatnr.interop.python_control",
    "tracking_tasks": "flatnr.comparison.tasks",
    "baselines": "flatnr.comparison.baselines",
}
"""Old module name below ``flatnr`` → the module's path now."""


def target(name):
    """The module path now of the old path ``name`` (``flatnr.…``), or None if it did not
    move."""
    head, _, rest = name.partition(".")
    if head != "flatnr" or not rest:
        return None
    old, _, below = rest.partition(".")
    if old not in MOVED:
        return None
    return MOVED[old] + (f".{below}" if below else "")


class _AliasFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds an old path and loads it as the module it moved to."""

    def find_spec(self, name, path=None, target_module=None):
        moved = target(name)
        return None if moved is None else importlib.util.spec_from_loader(name, self)

    def create_module(self, spec):
        module = importlib.import_module(target(spec.name))
        self._spec = module.__spec__
        return module

    def exec_module(self, module):
        # The import machinery gave the module the alias's spec; it keeps its own.
        module.__spec__ = self._spec


def install():
    """Put the alias finder first on ``sys.meta_path`` (once): before the path finder,
    which would otherwise load ``flatnr.baselines.mpc`` a second time under that name."""
    if not any(isinstance(finder, _AliasFinder) for finder in sys.meta_path):
        sys.meta_path.insert(0, _AliasFinder())


install()
