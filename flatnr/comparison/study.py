"""Flat NR against pure pursuit, Stanley, LQR, MPC and NMPC on the same plant (§IV-B's
dynamic bicycle), with the same metrics and the compute per control step.

:func:`compare` builds the table that ``python -m flatnr compare`` prints (:func:`table`);
the plant loop and the scores are :mod:`flatnr.comparison.loop`'s, the tuning sweep
:mod:`flatnr.comparison.tuning`'s, the recording the book reads
:mod:`flatnr.comparison.recording`'s (their names are importable from here too).
"""

import os

from . import baselines
from . import tasks as tracking_tasks
from .loop import (
    CONTROL_PERIOD,
    DIVERGED,
    FAILED_SOLVES,
    FINE_STEP,
    METRICS,
    Run,
    core_step_us,
    metrics,
    plant_field,
    run,
    side_by_side,
    solver_counts,
    step_times,
)
from .recording import (
    OUTPUT,
    RECORDED,
    STORED_CONTROLLERS,
    STORED_EVERY,
    document,
    json_value,
    recorded,
    recorded_positions,
    trajectories_path,
    trajectory_key,
    write,
)
from .tuning import CHEAPER, GRIDS, TOLERANCE, chosen_gains, tune

DESCRIPTION = ("Run flat NR, pure pursuit, Stanley, LQR, MPC and NMPC on the same bicycle "
               "plant over the tracking tasks, without and with actuator limits, and print "
               "the errors and the compute per control step (flatnr.comparison).")
"""The ``compare`` command's description."""

CONTROLLERS = ("nr", "pure-pursuit", "stanley", "lqr", "mpc", "nmpc")
"""The controllers :func:`compare` runs by default (those of the recorded comparison), by
:data:`flatnr.comparison.baselines.BASELINES` name; "mpc-rti" and "stanley-pr" run when named."""


class Rows(list):
    """The rows of :func:`compare`, with the load averages (1, 5, 15 min) at its start and
    end (``load_average_start``, ``load_average_end``), which a recording stores."""

    load_average_start = None
    load_average_end = None


def compare(tasks=None, controllers=CONTROLLERS, *, progress=None, core=True, keep=None):
    """Every controller on every task, without and with the task's limits.

    Parameters
    ----------
    tasks : sequence of str, optional
        Task names (default: every scored task).
    controllers : sequence of str
        Controller names (default :data:`CONTROLLERS`).
    progress : callable, optional
        ``progress(done, total, label)`` after each run.
    core : bool
        Also time NR's compiled core (:func:`core_step_us`) for its rows.
    keep : callable, optional
        ``keep(row, result)`` with each row and its :class:`Run` (to store trajectories).

    Returns
    -------
    Rows
        One row per (task, controller, limits): ``task``, ``controller``, ``limits``
        (bool), ``rms_error``, ``max_error`` [m], ``step_us_mean``, ``step_us_p99`` [µs],
        the other scores of :func:`metrics`, ``core_step_us`` (NR's rows), ``failure``,
        the solver's outcomes (:func:`flatnr.comparison.loop.solver_counts`).
    """
    names = list(tracking_tasks.tasks()) if tasks is None else list(tasks)
    for task in names:
        tracking_tasks.get_task(task)
    for controller in controllers:
        baselines.get(controller)
    rows, total = Rows(), len(names) * len(controllers) * 2
    rows.load_average_start = list(os.getloadavg())
    for task in names:
        for controller in controllers:
            core_time = (core_step_us(task) if core and controller == "nr" else None)
            for limited in (False, True):
                result = run(controller, task, limits=limited)
                scores = metrics(result)
                mean, p99 = step_times(result)
                rows.append({"task": task, "controller": controller, "limits": limited,
                             **scores, "step_us_mean": mean, "step_us_p99": p99,
                             "core_step_us": core_time, "failure": result.failure,
                             **solver_counts(result)})
                if keep is not None:
                    keep(rows[-1], result)
                if progress is not None:
                    progress(len(rows), total, f"{task} {controller}"
                                               f"{' limited' if limited else ''}")
    rows.load_average_end = list(os.getloadavg())
    return rows


def table(rows):
    """The rows of :func:`compare` as a text table."""
    header = (f"{'task':<19}{'controller':<14}{'limits':<8}{'rms [m]':>10}{'max [m]':>10}"
              f"{'heading':>9}{'viol.':>7}{'sat.':>7}{'step µs':>10}{'p99 µs':>10}")
    lines = [header, "-" * len(header)]
    for row in rows:
        step = f"{row['step_us_mean']:10.1f}{row['step_us_p99']:10.1f}"
        if row.get("core_step_us") is not None:
            step += f"  (compiled core {row['core_step_us']:.2f} µs/step)"
        lines.append(f"{row['task']:<19}{row['controller']:<14}"
                     f"{'yes' if row['limits'] else 'no':<8}{row['rms_error']:10.3g}"
                     f"{row['max_error']:10.3g}{row['rms_heading_error']:9.3g}"
                     f"{row['violations']:7.2f}{row['saturated']:7.2f}{step}"
                     + (f"  FAILED: {row['failure']}" if row["failure"] else "")
                     + (f"  SOLVER FAILED in {row['failed_solves']:.0%} of {row['solves']} "
                        f"solves ({row['iteration_limit']} at the iteration limit, "
                        f"{row['inaccurate']} inaccurate, {row['infeasible']} infeasible)"
                        if row.get("solver_failed") else ""))
    return "\n".join(lines)


__all__ = ["CHEAPER", "CONTROLLERS", "CONTROL_PERIOD", "DESCRIPTION", "DIVERGED",
           "FAILED_SOLVES", "FINE_STEP", "GRIDS", "METRICS", "OUTPUT", "RECORDED",
           "Rows", "Run", "STORED_CONTROLLERS", "STORED_EVERY", "TOLERANCE", "chosen_gains",
           "compare", "core_step_us", "document", "json_value", "metrics",
           "plant_field", "recorded", "recorded_positions", "run", "side_by_side",
           "solver_counts", "step_times", "table", "trajectories_path",
           "trajectory_key", "tune", "write"]
