"""Running the closed loop: :func:`flatnr.simulate` and its compiled core.

:mod:`~flatnr.simulation.run` (:func:`flatnr.simulate`, :class:`flatnr.Simulation`),
:mod:`~flatnr.simulation.kernels` (the generated numba core), :mod:`~flatnr.simulation.batch`
(many starts at once) and :mod:`~flatnr.simulation.montecarlo` (seeded studies on any
executor).
"""

from .batch import BatchSummary, simulate_batch
from .montecarlo import monte_carlo
from .run import METHODS, SINGULAR_TOLERANCE, Simulation, simulate

__all__ = ["BatchSummary", "METHODS", "SINGULAR_TOLERANCE", "Simulation", "monte_carlo",
           "simulate", "simulate_batch"]
