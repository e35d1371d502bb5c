"""The documented tuning of the comparison: each controller's gains swept on the unscored
tuning tasks (:func:`flatnr.comparison.tasks.tuning_tasks`), and the gains every controller
runs with by default (:func:`chosen_gains`).
"""

import itertools
import json
import math
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from . import tasks as tracking_tasks
from .loop import json_value, metrics, run

TUNING = Path(__file__).resolve().parents[2] / "comparison" / "tuning.json"
"""The recorded sweeps (:func:`record_tuning`): every combination's score, which a rerun
reproduces exactly (the scores do not depend on the machine's load)."""
Q_GRID = ((100.0, 100.0, 1.0, 1.0, 0.1), (1000.0, 1000.0, 1.0, 1.0, 0.1),
          (10000.0, 10000.0, 1.0, 1.0, 0.1))
"""The predictive controllers' state weights tried: the position entries (1/m²) vary, the
heading, speed and steering weights are kept at 1, 1 and 0.1."""
SPEED_GRID = {"speed_proportional": (1.0, 2.0, 4.0), "speed_integral": (0.25, 0.5, 1.0),
              "along_gain": (0.25, 0.5, 1.0)}
"""The speed PI's gains tried for the lateral laws (k_p [1/s], k_i [1/s²], k_s [1/s])."""
GRIDS = {
    "nr": {"alpha": (10.0, 30.0, 60.0), "T": (0.2, 0.4, 0.8)},
    "pure-pursuit": {"lookahead_minimum": (0.5, 1.0, 2.0), "lookahead_gain": (0.1, 0.3, 0.6),
                     **SPEED_GRID},
    "stanley": {"cross_track_gain": (2.0, 4.0, 8.0), "softening_speed": (0.1, 0.25, 0.5),
                **SPEED_GRID},
    "lqr": {"position_weight": (100.0, 1000.0, 10000.0),
            "steering_rate_weight": (10.0, 100.0, 1000.0)},
    "mpc": {"N": (20, 40, 60, 80), "Q": Q_GRID, "R": ((0.1, 0.1), (1.0, 1.0), (10.0, 10.0))},
    "nmpc": {"N": (20, 40, 60), "Q": Q_GRID},
}
"""The tuning sweep of each controller: gain name → values tried (every combination).
NR's α values bracket the paper's 30 and lie above ``flatnr.alpha_threshold(1, T)``, the α
above which the k = 1 chain is stable (5, 2.5, 1.25 [1/s] for T = 0.2, 0.4, 0.8 s); the
lateral laws' gains are swept with their speed PI (:data:`SPEED_GRID`). The MPC's horizon
N [steps of dt] runs from 0.4 s to 1.6 s, its state weights over :data:`Q_GRID` and its
input weights R [s⁴/m², s²/rad²] over three decades; NMPC's horizon (to 1.2 s: each of
its steps costs milliseconds) and state weights are swept on their own, its R is the
MPC's."""
CHEAPER = {"mpc": "N", "nmpc": "N"}
"""Controller → the gain whose smaller values cost less compute per step (the predictive
controllers' horizon: the problem grows with N)."""
TOLERANCE = 1e-3
"""Two scores closer than this [m] are as good as each other: a millimetre of RMS position
error is far below what a vehicle's localisation resolves (centimetres for RTK-GNSS). For
a controller of :data:`CHEAPER`, :func:`flatnr.comparison.tuning.choose` takes the cheapest
combination within it
of the best."""


def sweep(name, grid=None, *, tasks=None):
    """Every combination of ``grid`` run on the tuning tasks.

    Parameters
    ----------
    name : str
        A key of :data:`flatnr.comparison.tuning.GRIDS`.
    grid : dict, optional
        Gain name → values (default ``GRIDS[name]``).
    tasks : sequence of Task, optional
        Default :func:`flatnr.comparison.tasks.tuning_tasks`.

    Returns
    -------
    list of dict
        ``gains``; ``runs``: the RMS position error [m] after the transient of each task
        without and with its limits, in that order (inf when a run fails); ``score``: their
        mean.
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
        runs = [metrics(run(name, task, limits=limited, gains=gains))["rms_error"]
                for task in tasks for limited in (False, True)]
        table.append({"gains": gains, "runs": runs, "score": float(np.mean(runs))})
    return table


def choose(name, table):
    """The rule that picks a controller's gains from its sweep's ``table`` (rows with
    ``gains`` and ``score``): the lowest score; for a controller of :data:`CHEAPER`, the
    smallest value of its costly gain among the rows within :data:`TOLERANCE` of the
    lowest score (ties: the lower score)."""
    lowest = min(row["score"] for row in table)
    if name in CHEAPER and math.isfinite(lowest):
        near = [row for row in table if row["score"] <= lowest + TOLERANCE]
        return min(near, key=lambda row: (row["gains"][CHEAPER[name]], row["score"]))["gains"]
    return min(table, key=lambda row: row["score"])["gains"]


def tune(name, grid=None, *, tasks=None):
    """The sweep of ``name``'s gains (:func:`flatnr.comparison.tuning.sweep`) and the rule's pick
    (:func:`flatnr.comparison.tuning.choose`).

    Returns
    -------
    best : dict
        The gains :func:`flatnr.comparison.tuning.choose` picks.
    table : list of (dict, float)
        Every combination and its score [m].
    """
    table = sweep(name, grid, tasks=tasks)
    return choose(name, table), [(row["gains"], row["score"]) for row in table]


def _plain(value):
    """``value`` with tuples as lists (as JSON reads it back)."""
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, tuple | list):
        return [_plain(item) for item in value]
    return value


def record_tuning(path=TUNING, names=None, *, progress=None):
    """Run every sweep of :data:`flatnr.comparison.tuning.GRIDS` (or those of ``names``) and write
    them as JSON to
    ``path``: ``tolerance``, the tuning ``tasks`` and, per controller, its ``grid`` and
    ``table`` (:func:`flatnr.comparison.tuning.sweep`'s rows, non-finite scores as null).
    ``progress(name)`` is
    called before each sweep. Returns ``path``."""
    path = Path(path)
    names = list(GRIDS) if names is None else list(names)
    document = (recorded_tuning(path) if path.is_file() else
                {"tolerance": TOLERANCE, "sweeps": {}})
    document["tolerance"] = TOLERANCE
    document["tasks"] = [task.name for task in tracking_tasks.tuning_tasks()]
    for name in names:
        if progress is not None:
            progress(name)
        table = [{"gains": _plain(row["gains"]), "runs": [json_value(v) for v in row["runs"]],
                  "score": json_value(row["score"])} for row in sweep(name)]
        document["sweeps"][name] = {"grid": _plain(GRIDS[name]), "table": table}
        temporary = path.with_name(f".{path.name}.tmp")
        temporary.write_text(json.dumps(document, indent=1, allow_nan=False) + "\n")
        temporary.replace(path)
    return path


def recorded_tuning(path=TUNING):
    """The recorded sweeps at ``path`` (:func:`record_tuning`'s document), null scores as
    inf.

    Raises
    ------
    ParameterError
        When there is no recording at ``path``.
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError("path", f"no recorded sweeps at {path}; run "
                                     f"flatnr.comparison.tuning.record_tuning()")
    document = json.loads(path.read_text())
    for entry in document["sweeps"].values():
        for row in entry["table"]:
            row["runs"] = [math.inf if v is None else v for v in row["runs"]]
            row["score"] = math.inf if row["score"] is None else row["score"]
    return document


UNITS = {"alpha": "1/s", "T": "s", "lookahead_minimum": "m", "lookahead_gain": "s",
         "cross_track_gain": "1/s", "softening_speed": "m/s", "speed_proportional": "1/s",
         "speed_integral": "1/s²", "along_gain": "1/s", "position_weight": "1/m²",
         "heading_weight": "1/rad²", "speed_weight": "s²/m²", "steering_weight": "1/rad²",
         "acceleration_weight": "s⁴/m²", "steering_rate_weight": "s²/rad²",
         "N": "steps of dt", "Q": "1/m², 1/m², 1/rad², s²/m², 1/rad²", "R": "s⁴/m², s²/rad²"}
"""The unit of each gain :func:`chosen_gains` lists."""
LISTED = {"nr": ("alpha", "T"),
          "pure-pursuit": ("lookahead_minimum", "lookahead_gain", "speed_proportional",
                           "speed_integral", "along_gain"),
          "stanley": ("cross_track_gain", "softening_speed", "speed_proportional",
                      "speed_integral", "along_gain"),
          "lqr": ("position_weight", "heading_weight", "speed_weight", "steering_weight",
                  "acceleration_weight", "steering_rate_weight"),
          "mpc": ("N", "Q", "R"), "nmpc": ("N", "Q", "R")}
"""The gains :func:`chosen_gains` lists, by controller (the solvers' settings are
documented in their modules)."""


def chosen_gains():
    """The gains every controller runs with by default: its class's ``DEFAULTS`` (tuned by
    :func:`tune` where :data:`flatnr.comparison.tuning.GRIDS` has a sweep), the lateral laws' servo
    and the
    predictive controllers' terminal weight.

    Returns
    -------
    list of dict
        ``controller``, ``gain`` (the keyword), ``value``, ``unit``, ``tuned`` (bool).
    """
    from . import baselines
    from .baselines import loops

    rows = []
    for name, listed in LISTED.items():
        values = baselines.get(name).DEFAULTS
        rows += [(name, gain, values[gain], UNITS[gain]) for gain in listed]
        if name in ("pure-pursuit", "stanley"):
            rows.append((name, "servo time constant τ_δ", loops.SERVO_TIME_CONSTANT, "s"))
        if name in ("mpc", "nmpc"):
            rows.append((name, "Q_terminal", "10 Q", "as Q"))
    return [{"controller": name, "gain": gain, "value": value, "unit": unit,
             "tuned": gain in GRIDS.get(name, {})} for name, gain, value, unit in rows]
