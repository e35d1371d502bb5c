"""flatnr: Newton-Raphson tracking control of differentially flat systems.

A reproduction of Ali Sabry & Notomista, "α-stability of Differentially Flat
Systems with Application to Newton-Raphson Tracking Control for Vehicle Dynamics",
and a tool for NR tracking of one's own flat system.

Quick start::

    import flatnr
    run = flatnr.simulate("bicycle", "spiral", alpha=30.0, T=0.8)   # §V, forward Euler
    run.error[-1]                        # |r - p| at t = 100 s [m]
    flatnr.alpha_threshold(1, 0.8)       # the exact α above which the k = 1 chain is stable

The subpackages are the book's parts, each layer importing only those below it:
:mod:`flatnr.system` (declaring a flat system: the model, Φ's derivation, the chain, the
controllers, references), :mod:`flatnr.theory` (the linear α-stability analysis),
:mod:`flatnr.conditions` (plants, limits, barriers), :mod:`flatnr.simulation` (the run and
its compiled core, batches, Monte-Carlo), :mod:`flatnr.models` (the vehicles and the other
book systems), :mod:`flatnr.paper` (the paper's scenarios and figures),
:mod:`flatnr.interop` (python-control), :mod:`flatnr.comparison` (the usual trackers) and
:mod:`flatnr.cli` (the command line). The modules' old paths (``flatnr.linear``,
``flatnr.baselines``, …) are aliases (:mod:`flatnr.aliases`), and every module on the API
page is an attribute of the package. Every public name is documented on the book's API
reference page (``book/api.md``, ``_build/html/book/api.html`` once the book is built).
"""

import importlib

from . import aliases, paper
from .errors import ParameterError, TrajectoryError
from .interop.python_control import reference_from_trajectory, to_nlsys
from .models import bicycle, unicycle
from .simulation import BatchSummary, Simulation, monte_carlo, simulate, simulate_batch
from .symbols import T, alpha, s, t
from .system import (
    CONTROLLERS,
    FlatModel,
    Reference,
    constant,
    get_model,
    get_reference,
    sine,
    spiral,
)
from .theory import (
    LinearNR,
    alpha_threshold,
    augmented_matrix,
    chain_limits,
    characteristic_polynomial,
    hurwitz_determinants,
    is_hurwitz,
    p_alpha,
    p_terms,
    predictor_matrices,
    q_polynomial,
    routh_table,
    stabilised_chain,
    sufficient_condition,
    tracking_error,
    trivial_system,
)

SUBPACKAGES = ("system", "theory", "conditions", "simulation", "models", "paper", "interop",
               "comparison", "cli")
"""The book's parts, bottom layer first."""


def __getattr__(name):
    """A subpackage, or a module of the API page by its old name (``flatnr.barriers``),
    imported on first use."""
    if name in aliases.MOVED or name in SUBPACKAGES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "BatchSummary",
    "CONTROLLERS",
    "FlatModel",
    "LinearNR",
    "ParameterError",
    "Reference",
    "Simulation",
    "T",
    "TrajectoryError",
    "alpha",
    "alpha_threshold",
    "augmented_matrix",
    "bicycle",
    "chain_limits",
    "characteristic_polynomial",
    "constant",
    "get_model",
    "get_reference",
    "hurwitz_determinants",
    "is_hurwitz",
    "monte_carlo",
    "p_alpha",
    "p_terms",
    "paper",
    "predictor_matrices",
    "q_polynomial",
    "reference_from_trajectory",
    "routh_table",
    "s",
    "simulate",
    "simulate_batch",
    "sine",
    "spiral",
    "stabilised_chain",
    "sufficient_condition",
    "t",
    "to_nlsys",
    "tracking_error",
    "trivial_system",
    "unicycle",
]
