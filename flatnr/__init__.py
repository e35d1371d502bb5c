"""flatnr: Newton-Raphson tracking control of differentially flat systems.

A reproduction of Ali Sabry & Notomista, "α-stability of Differentially Flat
Systems with Application to Newton-Raphson Tracking Control for Vehicle Dynamics",
and a tool for NR tracking of one's own flat system.

Quick start::

    import flatnr
    run = flatnr.simulate("bicycle", "spiral", alpha=30.0, T=0.8)   # §V, forward Euler
    run.error[-1]                        # |r - p| at t = 100 s [m]
    flatnr.alpha_threshold(1, 0.8)       # the exact α above which the k = 1 chain is stable

A model is a :class:`FlatModel` declared in sympy (see :mod:`flatnr.unicycle`);
its flat chain is ``model.chain``, its controllers ``model.controllers``.
Every public name is documented on the book's API reference page (``book/api.md``,
``_build/html/book/api.html`` once the book is built).
"""

from . import bicycle, chain_limits, paper, tracking_error, unicycle
from .batch import BatchSummary, simulate_batch
from .control_systems import reference_from_trajectory, to_nlsys
from .controllers import CONTROLLERS
from .errors import ParameterError, TrajectoryError
from .linear import (
    LinearNR,
    alpha_threshold,
    augmented_matrix,
    characteristic_polynomial,
    p_alpha,
    p_terms,
    predictor_matrices,
    q_polynomial,
    stabilised_chain,
    sufficient_condition,
    trivial_system,
)
from .model import FlatModel
from .montecarlo import monte_carlo
from .paper import get_model
from .references import Reference, constant, get_reference, sine, spiral
from .routh import hurwitz_determinants, is_hurwitz, routh_table
from .simulation import Simulation, simulate
from .symbols import T, alpha, s, t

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
