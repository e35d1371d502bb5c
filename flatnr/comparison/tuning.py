"""The documented tuning of the comparison: each controller's gains swept on the unscored
tuning tasks (:func:`flatnr.comparison.tasks.tuning_tasks`), and the gains every controller
runs with by default (:func:`chosen_gains`).
"""

import itertools
import math

import numpy as np

from ..errors import ParameterError
from . import tasks as tracking_tasks
from .loop import metrics, run

GRIDS = {
    "nr": {"alpha": (10.0, 30.0, 60.0), "T": (0.2, 0.4, 0.8)},
    "pure-pursuit": {"lookahead_minimum": (0.5, 1.0, 2.0), "lookahead_gain": (0.1, 0.3, 0.6)},
    "stanley": {"cross_track_gain": (2.0, 4.0, 8.0), "softening_speed": (0.1, 0.25, 0.5)},
    "lqr": {"position_weight": (100.0, 1000.0, 10000.0),
            "steering_rate_weight": (10.0, 100.0, 1000.0)},
    "mpc": {"N": (20, 40, 60, 80),
            "Q": ((100.0, 100.0, 1.0, 1.0, 0.1), (1000.0, 1000.0, 1.0, 1.0, 0.1),
                  (10000.0, 10000.0, 1.0, 1.0, 0.1))},
}
"""The tuning sweep of each controller: gain name → values tried (every combination).
NR's α values bracket the paper's 30 and lie above ``flatnr.alpha_threshold(1, T)``, the α
above which the k = 1 chain is stable (5, 2.5, 1.25 [1/s] for T = 0.2, 0.4, 0.8 s); the
speed PI of the lateral laws is not swept. The MPC's horizon N [steps of dt] runs from
0.4 s to 1.6 s and its state weights Q vary in the position entries (1/m²), the heading,
speed and steering weights kept at 1, 1 and 0.1; its input weights R are not swept. NMPC
uses what the MPC's sweep chose (:mod:`flatnr.baselines.nmpc` imports those constants):
the same cost, horizon and limits."""

CHEAPER = {"mpc": "N"}
"""Controller → the gain whose smaller values cost less compute per step (the MPC's
horizon: the QP grows with N)."""

TOLERANCE = 0.01
"""For a controller of :data:`CHEAPER`, :func:`tune` picks the cheapest combination whose
score is within this fraction of the best: a longer horizon is kept only while it lowers
the score by more than 1 %."""


def tune(name, grid=None, *, tasks=None):
    """The sweep of ``name``'s gains on the tuning tasks: every combination of ``grid``.

    Parameters
    ----------
    name : str
        A key of :data:`GRIDS`.
    grid : dict, optional
        Gain name → values (default ``GRIDS[name]``).
    tasks : sequence of Task, optional
        Default :func:`flatnr.tracking_tasks.tuning_tasks`.

    Returns
    -------
    best : dict
        The gains with the lowest score; for a controller of :data:`CHEAPER`, the
        combination with the smallest value of that gain among those whose score is within
        :data:`TOLERANCE` of the lowest (ties: the lower score).
    table : list of (dict, float)
        Every combination and its score: the mean over the tasks, each run without and with
        its limits, of the RMS position error [m] after the transient (inf when a run
        fails).
    """
    if name not in GRIDS:
        raise ParameterError("name", f"no tuning sweep for {name!r}; use one of "
                                     f"{', '.join(GRIDS)}")
    grid = GRIDS[name] if grid is None else grid
    tasks = tracking_tasks.tuning_tasks() if tasks is None else tasks
    keys = list(grid)
    table = []
    for values in itertools.product(*(grid[key] for key in keys)):
        gains = dict(zip(keys, values, strict=True))
        scores = [metrics(run(name, task, limits=limited, gains=gains))["rms_error"]
                  for task in tasks for limited in (False, True)]
        table.append((gains, float(np.mean(scores))))
    lowest = min(score for _, score in table)
    if name in CHEAPER and math.isfinite(lowest):
        near = [row for row in table if row[1] <= lowest * (1 + TOLERANCE)]
        best = min(near, key=lambda row: (row[0][CHEAPER[name]], row[1]))[0]
    else:
        best = min(table, key=lambda row: row[1])[0]
    return best, table


def chosen_gains():
    """The gains every controller runs with by default: the constants of
    :mod:`flatnr.baselines` (tuned by :func:`tune` where :data:`GRIDS` has a sweep).

    Returns
    -------
    list of dict
        ``controller``, ``gain`` (the keyword), ``value``, ``unit``, ``tuned`` (bool).
    """
    from .baselines import loops, lqr, mpc, nr, pure_pursuit, stanley

    rows = [("nr", "alpha", nr.ALPHA, "1/s"), ("nr", "T", nr.HORIZON, "s"),
            ("pure-pursuit", "lookahead_minimum", pure_pursuit.LOOKAHEAD_MINIMUM, "m"),
            ("pure-pursuit", "lookahead_gain", pure_pursuit.LOOKAHEAD_GAIN, "s"),
            ("stanley", "cross_track_gain", stanley.CROSS_TRACK_GAIN, "1/s"),
            ("stanley", "softening_speed", stanley.SOFTENING_SPEED, "m/s")]
    for name in ("pure-pursuit", "stanley"):
        rows += [(name, "speed_proportional", loops.SPEED_PROPORTIONAL, "1/s"),
                 (name, "speed_integral", loops.SPEED_INTEGRAL, "1/s²"),
                 (name, "along_gain", loops.ALONG_GAIN, "1/s"),
                 (name, "servo time constant τ_δ", loops.SERVO_TIME_CONSTANT, "s")]
    rows += [("lqr", "position_weight", lqr.POSITION_WEIGHT, "1/m²"),
             ("lqr", "heading_weight", lqr.HEADING_WEIGHT, "1/rad²"),
             ("lqr", "speed_weight", lqr.SPEED_WEIGHT, "s²/m²"),
             ("lqr", "steering_weight", lqr.STEERING_WEIGHT, "1/rad²"),
             ("lqr", "acceleration_weight", lqr.ACCELERATION_WEIGHT, "s⁴/m²"),
             ("lqr", "steering_rate_weight", lqr.STEERING_RATE_WEIGHT, "s²/rad²")]
    for name in ("mpc", "nmpc"):
        rows += [(name, "N", mpc.HORIZON, "steps of dt"),
                 (name, "Q", mpc.STATE_WEIGHTS, "1/m², 1/m², 1/rad², s²/m², 1/rad²"),
                 (name, "R", mpc.INPUT_WEIGHTS, "s⁴/m², s²/rad²"),
                 (name, "Q_terminal", "10 Q", "as Q")]
    swept = {(name, gain) for name, grid in GRIDS.items() for gain in grid}
    swept |= {("nmpc", gain) for gain in GRIDS["mpc"]}
    return [{"controller": name, "gain": gain, "value": value, "unit": unit,
             "tuned": (name, gain) in swept} for name, gain, value, unit in rows]
