"""The linear α-stability analysis (§II–§III): NR on linear systems and on the flat chain.

:mod:`~flatnr.theory.linear` (LinearNR, P_α, the exact threshold),
:mod:`~flatnr.theory.routh` (Routh–Hurwitz tests), :mod:`~flatnr.theory.delay` (the exact
delay margin), :mod:`~flatnr.theory.chain_limits` (the chain's accuracy and Euler limits) and
:mod:`~flatnr.theory.tracking_error` (the steady tracking error of a reference).
"""

from . import chain_limits, delay, tracking_error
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
from .routh import hurwitz_determinants, is_hurwitz, routh_table

__all__ = ["LinearNR", "alpha_threshold", "augmented_matrix", "chain_limits",
           "characteristic_polynomial", "delay", "hurwitz_determinants", "is_hurwitz",
           "p_alpha", "p_terms", "predictor_matrices", "q_polynomial", "routh_table",
           "stabilised_chain", "sufficient_condition", "tracking_error", "trivial_system"]
