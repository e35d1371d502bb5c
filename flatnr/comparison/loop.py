"""The plant loop every controller of the comparison runs in, its scores and its step
times (§IV-B's dynamic bicycle).

:func:`run`: every control period ``dt`` (zero-order hold) the controller's
``step(state, t)`` gives (a, ω_δ); the plant's inputs are clipped to the limits and the
bicycle's numeric field (the expressions of ``model.numeric.field()``, lambdified for
scalars) is integrated by forward Euler at ``fine_step`` until the next control instant,
with a held and δ clipped to its limits. Each ``step`` call is timed alone with
``time.perf_counter_ns``, after one untimed call at the initial state followed by
``reset`` (what a controller builds or compiles on first use is not a per-step cost).
NR's compiled core is timed separately (:func:`core_step_us`: :func:`flatnr.simulate`'s
run time over its steps). :func:`metrics` scores a :class:`Run` after its task's
transient window; :func:`side_by_side` times controllers in alternation in one process.
"""

import inspect
import math
import time
from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..errors import ParameterError, require_number
from . import baselines
from . import tasks as tracking_tasks
from .baselines.base import check_limits, check_period
from .baselines.loops import FlatReference, wrap

CONTROL_PERIOD = 0.02
"""The control period dt [s] of every controller (zero-order hold)."""

FINE_STEP = 1e-3
"""The plant's forward-Euler step [s] between control instants."""

METRICS = ("rms_error", "max_error", "rms_heading_error", "rms_acceleration",
           "rms_steering_rate", "violations", "saturated")
"""The accuracy and effort scores of a row, which a rerun reproduces exactly (the step
times are not reproducible)."""

DIVERGED = 1e6
"""A plant state component beyond this (in SI units) ends the run as diverged."""
FAILED_SOLVES = 0.01
"""A run whose solver failed (any outcome but "solved") in more than this fraction of its
solves is marked as such (:func:`solver_counts`)."""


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
    outcomes : dict or None
        A solver's outcomes in the run (the controller's ``outcomes``: how many solves
        ended in each of :data:`flatnr.comparison.baselines.predictive.OUTCOMES`), None for
        a controller without a solver.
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
    outcomes: dict = None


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
        A name of :data:`flatnr.comparison.baselines.BASELINES`, or a controller instance with the
        baselines' interface.
    task : Task or str
        A :mod:`flatnr.comparison.tasks` task or the name of a scored one.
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
    outcomes = getattr(controller, "outcomes", None)
    return Run(task, name, limits, np.arange(keep) * dt, states[:keep], commands[:keep],
               applied[:keep], step_ns[:done], failure,
               None if outcomes is None else dict(outcomes))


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
        controller that clips its own command, as all of :mod:`flatnr.comparison.baselines` do, has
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


def solver_counts(result):
    """The solver's outcomes in a :class:`Run`.

    Returns
    -------
    dict
        ``solves`` (0 for a controller without a solver), the counts ``iteration_limit``,
        ``inaccurate``, ``infeasible`` and ``solver_errors`` (any other failure),
        ``failed_solves`` (the fraction of solves not "solved", None without solves) and
        ``solver_failed`` (that fraction above :data:`flatnr.comparison.loop.FAILED_SOLVES`).
    """
    outcomes = result.outcomes or {}
    solves = sum(outcomes.values())
    failed = solves - outcomes.get("solved", 0)
    fraction = failed / solves if solves else None
    return {"solves": solves, "iteration_limit": outcomes.get("iteration_limit", 0),
            "inaccurate": outcomes.get("inaccurate", 0),
            "infeasible": outcomes.get("infeasible", 0),
            "solver_errors": outcomes.get("failed", 0), "failed_solves": fraction,
            "solver_failed": fraction is not None and fraction > FAILED_SOLVES}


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


def side_by_side(task="lane-change", controllers=("nr", "mpc"), *, steps=300, repeats=3,
                 limits=True):
    """The mean ``step`` time of each controller, measured in this process in alternation.

    Each of ``repeats`` rounds runs every controller in turn for ``steps`` control periods of
    ``task`` in the plant loop (:func:`run`); the step times of all rounds are pooled.

    Parameters
    ----------
    task : Task or str
    controllers : sequence of str
        Names of :data:`flatnr.comparison.baselines.BASELINES`.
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


def json_value(value):
    """``value``, or None for a float that is not finite (JSON has no NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
