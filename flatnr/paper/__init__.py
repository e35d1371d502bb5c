"""The paper (§IV, §V): its scenarios and printed formulas, its figures, the benchmark of its
scenarios, and the senior author's safety scenarios.

:mod:`~flatnr.paper.scenarios` (the models, gains and starts of §V, registered by name),
:mod:`~flatnr.paper.figures` (every figure of §V), :mod:`~flatnr.paper.benchmark` (timing
ratios against python-control and plain Python) and :mod:`~flatnr.paper.safety` (the lane
change and the obstacle of the senior author's MATLAB code).
"""

from .scenarios import DT, MODELS, SETTINGS, T_FINAL, Setting, get_model, printed_controls, setting

__all__ = ["DT", "MODELS", "SETTINGS", "Setting", "T_FINAL", "get_model", "printed_controls",
           "setting"]
