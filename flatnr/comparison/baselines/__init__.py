"""The controllers the comparison runs against flat NR, all commanding the bicycle's (a, ω_δ).

:data:`BASELINES` maps each name to its module; :func:`get` imports the module when first
asked (so a name whose module is not installed yet fails only when used). Every class has
``name``, ``__init__(model, reference, *, dt, limits=None, **gains)``, ``reset(state, t)``
and ``step(state, t) -> (a, ω_δ)``.
"""

import importlib

from ...errors import ParameterError

BASELINES = {
    "nr": "nr",
    "pure-pursuit": "pure_pursuit",
    "stanley": "stanley",
    "stanley-pr": "stanley_pr",
    "lqr": "lqr",
    "mpc": "mpc",
    "mpc-rti": "mpc_rti",
    "nmpc": "nmpc",
}
"""Controller name → module of :mod:`flatnr.comparison.baselines` holding its class."""


def get(name):
    """The controller class called ``name`` (a key of :data:`BASELINES`).

    Raises
    ------
    ParameterError
        For an unknown name, or one whose module is not available.
    """
    if not isinstance(name, str) or name not in BASELINES:
        raise ParameterError("controller", f"unknown controller {name!r}; use one of "
                                           f"{', '.join(BASELINES)}")
    try:
        module = importlib.import_module(f"{__name__}.{BASELINES[name]}")
    except ModuleNotFoundError as error:
        if error.name != f"{__name__}.{BASELINES[name]}":
            raise
        raise ParameterError("controller", f"{name!r} is not available in this installation "
                                           f"(no module flatnr.baselines.{BASELINES[name]})"
                             ) from None
    classes = [value for value in vars(module).values()
               if isinstance(value, type) and getattr(value, "name", None) == name]
    if len(classes) != 1:
        raise ParameterError("controller", f"flatnr.baselines.{BASELINES[name]} has no single "
                                           f"class named {name!r}")
    return classes[0]


def available():
    """The names of :data:`BASELINES` whose module can be imported."""
    names = []
    for name in BASELINES:
        try:
            get(name)
        except ParameterError:
            continue
        names.append(name)
    return names
