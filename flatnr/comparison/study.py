"""Flat NR against pure pursuit, Stanley, LQR, MPC and NMPC on the same plant (§IV-B's
dynamic bicycle), with the same metrics and the compute per control step.

The plant loop is the same for every controller (:func:`run`): every control period ``dt``
(zero-order hold) the controller's ``step(state, t)`` gives (a, ω_δ); the plant's inputs
are clipped to the limits and the bicycle's numeric field (the expressions of
``model.numeric.field()``, lambdified for scalars) is integrated by forward Euler at
``fine_step`` until the next control instant, with a held and δ clipped to its limits. Each
``step`` call is timed alone with ``time.perf_counter_ns``, after one untimed call at the
initial state followed by ``reset`` (what a controller builds or compiles on first use is
not a per-step cost). NR's compiled core is timed
separately (:func:`core_step_us`: :func:`flatnr.simulate`'s run time over its steps).

:func:`metrics` scores a :class:`Run` after its task's transient window; :func:`tune` is the
documented sweep of each controller's gains (:data:`GRIDS`) on the unscored tuning tasks;
:func:`compare` builds the table that ``python -m flatnr compare`` prints
(:func:`add_arguments`, :func:`main`); with ``--record`` it also writes the recording the
book reads, :data:`RECORDED` (the rows, the machine and the date, the default gains) and
the MPC and NMPC positions next to it (:func:`write`, :func:`recorded`,
:func:`recorded_positions`); ``--output FILE`` writes the same elsewhere (examples use
:data:`OUTPUT`, under the ignored out/ folder). :func:`side_by_side` times controllers in
alternation in one process.
"""

import inspect
import itertools
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sympy as sp

from ..errors import ParameterError, require_number
from ..output import write_files
from . import baselines
from . import tasks as tracking_tasks
from .baselines.loops import FlatReference, check_limits, check_period, wrap

DESCRIPTION = ("Run flat NR, pure pursuit, Stanley, LQR, MPC and NMPC on the same bicycle "
               "plant over the tracking tasks, without and with actuator limits, and print "
               "the errors and the compute per control step (flatnr.comparison).")
"""The ``compare`` command's description."""
CONTROL_PERIOD = 0.02
"""The control period dt [s] of every controller (zero-order hold)."""
FINE_STEP = 1e-3
"""The plant's forward-Euler step [s] between control instants."""
CONTROLLERS = ("nr", "pure-pursuit", "stanley", "lqr", "mpc", "nmpc")
"""The controllers :func:`compare` runs by default, by :data:`flatnr.baselines.BASELINES`
name."""
RECORDED = Path(__file__).resolve().parents[1] / "comparison" / "results.json"
"""The recorded comparison the book shows (written only by ``python -m flatnr compare
--record``)."""
OUTPUT = Path("out") / "comparison" / "results.json"
"""Where ``python -m flatnr compare --output`` writes by default in examples (the ignored
out/ folder)."""
STORED_CONTROLLERS = ("mpc", "nmpc")
"""The controllers whose positions a recording stores (:func:`trajectories_path`): the
expensive ones, which the book does not run live."""
STORED_EVERY = 5
"""A recording stores every this many control instants' positions (every 0.1 s)."""
METRICS = ("rms_error", "max_error", "rms_heading_error", "rms_acceleration",
           "rms_steering_rate", "violations", "saturated")
"""The accuracy and effort scores of a row, which a rerun reproduces exactly (the step
times are not reproducible)."""
DIVERGED = 1e6
"""A plant state component beyond this (in SI units) ends the run as diverged."""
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


def _scalar_field(model):
    """ż = F(z, u̇_d) of the model's chain as a scalar function (math module)."""
    chain = model.chain
    expressions = tuple(e.xreplace(model.parameter_values) for e in chain.vector_field)
    return sp.lambdify([*chain.z, *chain.controls], expressions, modules="math", cse=True)


_FIELDS = {}


def plant_field(model):
    """The plant's ż = F(z, u̇_d) at z = (p_x, p_y, θ, v, δ, a), u̇_d = (ω_δ, ȧ), scalar:
    the expressions of ``model.numeric.field()`` (one per model's numeric key)."""
    key = model.numeric_key
    if key not in _FIELDS:
        _FIELDS[key] = _scalar_field(model)
    return _FIELDS[key]


@dataclass
class Run:
    """One closed-loop run of :func:`run`; samples at the control instants.

    Attributes
    ----------
    task : Task
    controller : str
    limits : dict or None
        The limits applied (None: an unlimited run).
    t : numpy.ndarray, shape (N,)
        Control instants [s].
    states : numpy.ndarray, shape (N, 5)
        The plant state (p_x, p_y, θ, v, δ) at t.
    commands : numpy.ndarray, shape (N, 2)
        What the controller asked for, (a, ω_δ), before the plant's clipping (the last
        row repeats the one before: no command is computed at the final time).
    inputs : numpy.ndarray, shape (N, 2)
        What the plant applied.
    step_ns : numpy.ndarray, shape (N - 1,)
        The time of each ``step`` call [ns].
    failure : str or None
        Why the run stopped early (a diverged state or an error in the controller).
    """

    task: object
    controller: str
    limits: dict
    t: np.ndarray
    states: np.ndarray
    commands: np.ndarray
    inputs: np.ndarray
    step_ns: np.ndarray
    failure: str = None


def _euler(field_function, state, a, omega, steps, h, delta_limits):
    """``steps`` forward-Euler steps of the plant from ``state`` with (a, ω_δ) held."""
    p_x, p_y, theta, v, delta = state
    for _ in range(steps):
        d_px, d_py, d_theta, d_v, d_delta, _ = field_function(p_x, p_y, theta, v, delta, a,
                                                              omega, 0.0)
        p_x, p_y, theta = p_x + h * d_px, p_y + h * d_py, theta + h * d_theta
        v, delta = v + h * d_v, delta + h * d_delta
        if delta_limits is not None:
            delta = min(max(delta, delta_limits[0]), delta_limits[1])
    return [p_x, p_y, theta, v, delta]


def run(controller, task, *, limits=None, dt=CONTROL_PERIOD, fine_step=FINE_STEP, gains=None,
        duration=None):
    """Run ``controller`` on ``task`` in the common plant loop.

    Parameters
    ----------
    controller : str or object
        A name of :data:`flatnr.baselines.BASELINES`, or a controller instance with the
        baselines' interface.
    task : Task or str
        A :mod:`flatnr.tracking_tasks` task or the name of a scored one.
    limits : dict, bool or None
        The actuator limits (``{"a": (low, high) [m/s²], "omega_delta": … [rad/s],
        "delta": … [rad]}``), True for the task's own, None or False for none.
    dt : float
        The control period [s].
    fine_step : float
        The plant's Euler step [s]; ``dt`` must be a whole multiple of it.
    gains : dict, optional
        Keyword gains for a controller given by name.
    duration : float, optional
        The run's length [s] (default: the task's).

    Returns
    -------
    Run

    Raises
    ------
    ParameterError
        For an unknown controller or task, bad limits, steps or gains.
    """
    task = tracking_tasks.get_task(task)
    limits = check_limits(task.limits if limits is True else (limits or None))
    dt, fine_step = check_period(dt), require_number("fine_step", fine_step, "give a step in s")
    substeps = round(dt / fine_step)
    if substeps < 1 or not math.isclose(substeps * fine_step, dt, rel_tol=1e-9):
        raise ParameterError("fine_step", f"dt = {dt} must be a whole multiple of fine_step = "
                                          f"{fine_step}")
    duration = task.duration if duration is None else require_number(
        "duration", duration, "give the run's length in s")
    if duration < dt:
        raise ParameterError("duration", f"duration = {duration:g} s is shorter than one "
                                         f"control period dt = {dt:g} s; give duration >= dt")
    if isinstance(controller, str):
        kind = baselines.get(controller)
        gains = {} if gains is None else gains
        if not isinstance(gains, dict):
            raise ParameterError("gains", f"give a dict {{gain: value}}, got {gains!r}")
        known = [name for name in inspect.signature(kind).parameters
                 if name not in ("model", "reference", "dt", "limits")]
        for name in gains:
            if name not in known:
                raise ParameterError("gains", f"{controller} has no gain {name!r}; use "
                                              f"{', '.join(known)}")
        controller = kind(task.model, task.reference, dt=dt, limits=limits, **gains)
    elif not all(callable(getattr(controller, name, None)) for name in ("reset", "step")):
        raise ParameterError("controller", f"give a name of {', '.join(baselines.BASELINES)} "
                                           f"or an object with reset(state, t) and step(state, "
                                           f"t), got {controller!r}")
    name = getattr(controller, "name", type(controller).__name__)
    field_function = plant_field(task.model)
    delta_limits = None if limits is None else limits.get("delta")
    count = int(round(duration / dt))
    states = np.full((count + 1, 5), np.nan)
    commands = np.full((count + 1, 2), np.nan)
    applied = np.full((count + 1, 2), np.nan)
    step_ns = np.zeros(count, dtype=np.int64)
    state = [float(c) for c in task.initial]
    states[0] = state
    controller.reset(np.array(state), 0.0)
    try:
        controller.step(np.array(state), 0.0)
    except (ArithmeticError, ValueError, np.linalg.LinAlgError):
        pass
    controller.reset(np.array(state), 0.0)
    failure, done = None, 0
    for i in range(count):
        now = i * dt
        observed = np.array(state)
        try:
            start = time.perf_counter_ns()
            command = controller.step(observed, now)
            step_ns[i] = time.perf_counter_ns() - start
            command = np.asarray(command, dtype=float).reshape(2)
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as error:
            failure = f"the controller failed at t = {now:.3g} s: {error}"
            break
        if not np.all(np.isfinite(command)):
            failure = f"the controller gave {command.tolist()} at t = {now:.3g} s"
            break
        inputs = [_clip(command[0], limits, "a"), _clip(command[1], limits, "omega_delta")]
        commands[i], applied[i] = command, inputs
        try:
            state = _euler(field_function, state, inputs[0], inputs[1], substeps, fine_step,
                           delta_limits)
        except (ArithmeticError, ValueError) as error:
            failure = f"the plant failed after t = {now:.3g} s: {error}"
            break
        if not all(math.isfinite(c) and abs(c) < DIVERGED for c in state):
            failure = f"the plant state diverged after t = {now:.3g} s"
            break
        states[i + 1] = state
        done = i + 1
    if done:
        commands[done], applied[done] = commands[done - 1], applied[done - 1]
    keep = done + 1
    return Run(task, name, limits, np.arange(keep) * dt, states[:keep], commands[:keep],
               applied[:keep], step_ns[:done], failure)


def _clip(value, limits, name):
    if limits is None or name not in limits:
        return float(value)
    return float(min(max(value, limits[name][0]), limits[name][1]))


def _outside(values, bounds):
    """Where ``values`` lie outside ``bounds`` = (low, high), with a relative tolerance."""
    low, high = bounds
    tolerance = 1e-9 * max(1.0, abs(low), abs(high))
    return (values < low - tolerance) | (values > high + tolerance)


def _at_bound(values, bounds):
    low, high = bounds
    tolerance = 1e-9 * max(1.0, abs(low), abs(high))
    return (values <= low + tolerance) | (values >= high - tolerance)


def metrics(result):
    """The scores of a :class:`Run` after its task's transient window.

    Returns
    -------
    dict
        ``rms_error``, ``max_error`` [m]: of ‖r(t) - p(t)‖ at the control instants from the
        transient on; ``rms_heading_error`` [rad]: of wrap(θ - θ_r(t)), θ_r from flatness;
        ``rms_acceleration`` [m/s²], ``rms_steering_rate`` [rad/s]: of the applied inputs
        (the control effort); ``violations``: the fraction of control periods in which the
        controller asked for an input outside the task's limits (in a limited run a
        controller that clips its own command, as all of :mod:`flatnr.baselines` do, has
        none; the plant clips what one lets through); ``exceeded``: the number of samples
        at which the applied inputs or δ lie outside the applied limits (0 by
        construction); ``saturated``: the fraction of
        control periods with an applied input or δ at a limit (0 without limits);
        ``completed``: whether the run reached its duration. Scores of a run that did not
        complete are ``inf`` (errors) or computed on what it ran.
    """
    task = result.task
    times = result.t
    reference, _ = FlatReference(task.model, task.reference).at(times)
    error = np.hypot(reference[0] - result.states[:, 0], reference[1] - result.states[:, 1])
    heading = wrap(result.states[:, 2] - reference[2])
    scored = times >= task.transient - 1e-9
    expected = int(round(task.duration / (times[1] - times[0]))) + 1 if len(times) > 1 else 1
    completed = result.failure is None and len(times) >= expected
    periods = slice(0, max(len(times) - 1, 1))
    commands, inputs = result.commands[periods], result.inputs[periods]
    violating = np.zeros(len(commands), dtype=bool)
    for column, name in enumerate(("a", "omega_delta")):
        if name in task.limits:
            violating |= _outside(commands[:, column], task.limits[name])
    exceeded, saturated = 0, np.zeros(len(commands), dtype=bool)
    limits = result.limits or {}
    for column, name in enumerate(("a", "omega_delta")):
        if name in limits:
            exceeded += int(np.sum(_outside(inputs[:, column], limits[name])))
            saturated |= _at_bound(inputs[:, column], limits[name])
    if "delta" in limits:
        exceeded += int(np.sum(_outside(result.states[:, 4], limits["delta"])))
        saturated |= _at_bound(result.states[periods, 4], limits["delta"])
    if completed and np.any(scored):
        rms, largest = (float(np.sqrt(np.mean(error[scored] ** 2))),
                        float(np.max(error[scored])))
        rms_heading = float(np.sqrt(np.mean(heading[scored] ** 2)))
    else:
        rms = largest = rms_heading = math.inf
    return {"rms_error": rms, "max_error": largest, "rms_heading_error": rms_heading,
            "rms_acceleration": float(np.sqrt(np.mean(inputs[:, 0] ** 2))),
            "rms_steering_rate": float(np.sqrt(np.mean(inputs[:, 1] ** 2))),
            "violations": float(np.mean(violating)), "exceeded": exceeded,
            "saturated": float(np.mean(saturated)), "completed": completed}


def step_times(result):
    """(mean, 99th percentile) of the ``step`` times of a :class:`Run` [µs]."""
    if len(result.step_ns) == 0:
        return math.nan, math.nan
    microseconds = result.step_ns / 1e3
    return float(np.mean(microseconds)), float(np.percentile(microseconds, 99))


def core_step_us(task, alpha=None, T=None, *, fine_step=FINE_STEP):
    """NR's compiled core per step [µs]: :func:`flatnr.simulate` (forward Euler at
    ``fine_step``, the law evaluated every step) on ``task`` from its initial state, its
    run time over its steps, after one run that compiles it. None when the run fails."""
    from ..errors import TrajectoryError
    from ..simulation.run import simulate
    from .baselines import nr

    task = tracking_tasks.get_task(task)
    alpha = nr.ALPHA if alpha is None else alpha
    T = nr.HORIZON if T is None else T
    initial = dict(zip(("px0", "py0", "theta0", "v0", "delta0"), task.initial, strict=True))

    def once():
        return simulate(task.model, task.reference, alpha, T, dt=fine_step,
                        t_final=task.duration, a0=0.0, **initial)

    try:
        once()
        start = time.perf_counter_ns()
        result = once()
        elapsed = time.perf_counter_ns() - start
    except TrajectoryError:
        return None
    return elapsed / 1e3 / (len(result.t) - 1)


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
    list of dict
        One row per (task, controller, limits): ``task``, ``controller``, ``limits``
        (bool), ``rms_error``, ``max_error`` [m], ``step_us_mean``, ``step_us_p99`` [µs],
        the other scores of :func:`metrics`, ``core_step_us`` (NR's rows), ``failure``.
    """
    names = list(tracking_tasks.tasks()) if tasks is None else list(tasks)
    for task in names:
        tracking_tasks.get_task(task)
    for controller in controllers:
        baselines.get(controller)
    rows, total = [], len(names) * len(controllers) * 2
    for task in names:
        for controller in controllers:
            core_time = (core_step_us(task) if core and controller == "nr" else None)
            for limited in (False, True):
                result = run(controller, task, limits=limited)
                scores = metrics(result)
                mean, p99 = step_times(result)
                rows.append({"task": task, "controller": controller, "limits": limited,
                             **scores, "step_us_mean": mean, "step_us_p99": p99,
                             "core_step_us": core_time, "failure": result.failure})
                if keep is not None:
                    keep(rows[-1], result)
                if progress is not None:
                    progress(len(rows), total, f"{task} {controller}"
                                               f"{' limited' if limited else ''}")
    return rows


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
    for name, module in (("pure-pursuit", pure_pursuit), ("stanley", stanley)):
        rows += [(name, "speed_proportional", module.SPEED_PROPORTIONAL, "1/s"),
                 (name, "speed_integral", module.SPEED_INTEGRAL, "1/s²"),
                 (name, "along_gain", module.ALONG_GAIN, "1/s"),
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


def side_by_side(task="lane-change", controllers=("nr", "mpc"), *, steps=300, repeats=3,
                 limits=True):
    """The mean ``step`` time of each controller, measured in this process in alternation.

    Each of ``repeats`` rounds runs every controller in turn for ``steps`` control periods of
    ``task`` in the plant loop (:func:`run`); the step times of all rounds are pooled.

    Parameters
    ----------
    task : Task or str
    controllers : sequence of str
        Names of :data:`flatnr.baselines.BASELINES`.
    steps, repeats : int
    limits : bool
        Run with the task's limits.

    Returns
    -------
    dict
        Controller → {``mean_us``, ``median_us``, ``p99_us``, ``steps``}.
    """
    from ..errors import require_count

    task = tracking_tasks.get_task(task)
    steps = require_count("steps", steps, "give the control periods per run")
    repeats = require_count("repeats", repeats, "give the rounds")
    pooled = {name: [] for name in controllers}
    for _ in range(repeats):
        for name in controllers:
            result = run(name, task, limits=limits, duration=steps * CONTROL_PERIOD)
            if result.failure is not None:
                raise ParameterError("task", f"{name} failed on {task.name}: {result.failure}")
            pooled[name].append(result.step_ns)
    times = {}
    for name, parts in pooled.items():
        microseconds = np.concatenate(parts) / 1e3
        times[name] = {"mean_us": float(np.mean(microseconds)),
                       "median_us": float(np.median(microseconds)),
                       "p99_us": float(np.percentile(microseconds, 99)),
                       "steps": len(microseconds)}
    return times


def document(rows):
    """The JSON document of a recording: ``machine`` (``flatnr.bench.machine``, with the
    date), the loop's settings, the default gains (:func:`chosen_gains`) and the ``rows``
    of :func:`compare` (non-finite numbers as null)."""
    from ..paper.benchmark import machine

    return {"machine": machine(), "command": "python -m flatnr compare",
            "control_period": CONTROL_PERIOD, "fine_step": FINE_STEP,
            "gains": [{key: list(value) if isinstance(value, tuple) else value
                       for key, value in row.items()} for row in chosen_gains()],
            "rows": [{key: json_value(value) for key, value in row.items()} for row in rows]}


def trajectories_path(output):
    """The positions stored with the recording ``output``: ``<stem>-trajectories.npz``."""
    output = Path(output)
    return output.with_name(f"{output.stem}-trajectories.npz")


def trajectory_key(task, controller, limited):
    """The key of a run's positions in a :func:`trajectories_path` file."""
    return f"{task}__{controller}__{'limits' if limited else 'free'}"


def write(rows, runs, output):
    """Write a recording: :func:`document` of ``rows`` as JSON to ``output``, and the
    positions (p_x, p_y) [m] every ``STORED_EVERY`` control instants of ``runs``
    (key → :class:`Run`) as compressed arrays of shape (2, count) next to it
    (:func:`trajectories_path`), all or none (:func:`flatnr.output.write_files`).

    Returns
    -------
    pathlib.Path
        ``output``.
    """
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    arrays = {key: result.states[::STORED_EVERY, :2].T.copy() for key, result in runs.items()}
    write_files({
        trajectories_path(output): lambda stream: np.savez_compressed(stream, **arrays),
        output: lambda stream: stream.write((json.dumps(document(rows), indent=1,
                                                        allow_nan=False, ensure_ascii=False)
                                             + "\n").encode())})
    return output


def recorded(path=RECORDED):
    """The recorded comparison (:func:`write`'s JSON document) at ``path``.

    Raises
    ------
    ParameterError
        When there is no recording at ``path`` (run ``python -m flatnr compare --record``).
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError("path", f"no recording at {path}; run python -m flatnr compare "
                                     f"--record (or --output {path})")
    return json.loads(path.read_text())


def recorded_positions(task, controller, limited, path=RECORDED):
    """The stored positions of one recorded run: times [s], shape (count,), and (p_x, p_y)
    [m], shape (2, count).

    Raises
    ------
    ParameterError
        When the recording has no positions of that run.
    """
    with np.load(trajectories_path(path)) as stored:
        key = trajectory_key(task, controller, limited)
        if key not in stored:
            raise ParameterError("controller", f"the recording stores the positions of "
                                               f"{', '.join(STORED_CONTROLLERS)} only, not "
                                               f"{key}")
        positions = stored[key]
    return np.arange(positions.shape[1]) * STORED_EVERY * CONTROL_PERIOD, positions


def json_value(value):
    """``value``, or None for a float that is not finite (JSON has no NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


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
                     + (f"  FAILED: {row['failure']}" if row["failure"] else ""))
    return "\n".join(lines)


__all__ = ["CHEAPER", "CONTROLLERS", "GRIDS", "METRICS", "OUTPUT", "RECORDED", "Run",
           "TOLERANCE", "chosen_gains", "compare", "core_step_us",
           "document", "json_value", "metrics", "recorded", "recorded_positions", "run",
           "side_by_side", "step_times", "table", "trajectories_path", "trajectory_key",
           "tune", "write"]
