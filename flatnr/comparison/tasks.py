"""The tracking tasks of the comparison: references for the bicycle's rear axle, each with a
duration, an initial state, a transient window and the actuator limits of its limited run.

Scored tasks (``TASKS``, by name):

* "sine", "spiral": the paper's references of §V (:func:`flatnr.sine`,
  :func:`flatnr.spiral`) from the paper's starts with θ0 = π/2, v0 = 1 m/s, δ0 = 0, wheelbase
  2 m; the horizon is shortened from the paper's 100 s to :data:`PAPER_DURATION`. The
  sine slows to 0.2 m/s at its crests, where its δ_r reaches 83° (Φ): beyond the 30° of
  :data:`LIMITS`, so no limited run can follow it there.
* "lane-change": python-control's kinematic-car example (examples/kincar.py): wheelbase 3 m,
  from (0, -2, 0) to (100, 2, 0) at 10 m/s in 10 s, planned by
  ``control.flatsys.point_to_point`` on a 6-term polynomial basis and read by
  :func:`flatnr.reference_from_trajectory`; started on the plan.
* "stanley-course": the course of PythonRobotics' Stanley example, a natural cubic spline
  through (0, 0), (100, 0), (100, -30), (50, -20), (60, 0), reparametrised by arc length
  (:func:`stanley_course`) and travelled at 30 km/h; wheelbase 2.9 m; started 1 m to the
  left of the course.
* "figure-eight-slow", "figure-eight-fast": the lemniscate of Gerono
  r = (A sin ωt, A sin ωt cos ωt), A = 20 m, ω = 0.2 and 0.35 rad/s (speeds from
  A ω √(7/16) to A ω √2), one period each, started 1 m to the left of the reference
  (the fast one's a_r reaches 3.2 m/s², beyond the 3 m/s² of :data:`LIMITS`).

Every task is run without limits and with :data:`LIMITS` (the Stanley course with its
own steering limit of 30°, which :data:`LIMITS` has too). ``TUNING`` are the two
unscored tasks the gains are chosen on (:func:`flatnr.comparison.tuning.tune`): a circle and a
lane change at 15 m/s.
"""

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from ..errors import ParameterError
from ..models.bicycle import model as bicycle_model
from ..symbols import t
from ..system.references import Reference, sine, spiral

LIMITS = {"a": (-4.0, 3.0), "omega_delta": (-1.0, 1.0), "delta": (-math.pi / 6, math.pi / 6)}
"""The actuator limits of the limited runs: a ∈ [-4, 3] m/s², ω_δ ∈ [-1, 1] rad/s,
δ ∈ [-30°, 30°]."""
PAPER_DURATION = 60.0
"""The horizon of the paper's sine and spiral here [s] (the paper's is 100 s)."""
STANLEY_SPEED = 30 / 3.6
"""The Stanley course's speed [m/s] (30 km/h)."""
COURSE_POINTS = ((0.0, 0.0), (100.0, 0.0), (100.0, -30.0), (50.0, -20.0), (60.0, 0.0))
"""The Stanley course's way points [m] (PythonRobotics' stanley_controller.py)."""
COURSE_SAMPLES = 4001
"""Samples of the chord-length spline from which the arc-length spline is built."""


@dataclass(frozen=True)
class Task:
    """One tracking task.

    Attributes
    ----------
    name : str
    model : FlatModel
        The bicycle with the task's wheelbase.
    reference : Reference
        r(t) for the rear axle [m].
    duration : float
        The run's length [s].
    initial : tuple of float
        The plant's initial (p_x [m], p_y [m], θ [rad], v [m/s], δ [rad]).
    transient : float
        The errors are scored from this time on [s].
    limits : dict
        The limits of the task's limited run (see :data:`LIMITS`).
    """

    name: str
    model: object
    reference: Reference
    duration: float
    initial: tuple
    transient: float
    limits: dict


def offset_start(model, reference, lateral, time=0.0):
    """The reference state at ``time`` from flatness, moved ``lateral`` [m] to the left of
    the reference's heading: (p_x, p_y, θ_r, v_r, δ_r)."""
    from .baselines.loops import FlatReference

    state, _ = FlatReference(model, reference).at(time)
    theta = state[2]
    return (float(state[0] - lateral * math.sin(theta)),
            float(state[1] + lateral * math.cos(theta)), float(theta), float(state[3]),
            float(state[4]))


def kinematic_car(wheelbase):
    """python-control's kinematic car (examples/kincar.py) as a ``control.flatsys`` system:
    states (x, y, θ), inputs (v, δ), flat output the rear axle (x, y); ``wheelbase`` [m]."""
    import control.flatsys as flatsys

    def forward(x, u, params=None):
        theta_rate = u[0] / wheelbase * math.tan(u[1])
        return [np.array([x[0], u[0] * math.cos(x[2]), -u[0] * theta_rate * math.sin(x[2])]),
                np.array([x[1], u[0] * math.sin(x[2]), u[0] * theta_rate * math.cos(x[2])])]

    def reverse(zflag, params=None):
        theta = math.atan2(zflag[1][1], zflag[0][1])
        speed = zflag[0][1] * math.cos(theta) + zflag[1][1] * math.sin(theta)
        turn = zflag[1][2] * math.cos(theta) - zflag[0][2] * math.sin(theta)
        return (np.array([zflag[0][0], zflag[1][0], theta]),
                np.array([speed, math.atan2(turn, speed**2 / wheelbase)]))

    return flatsys.flatsys(forward, reverse, inputs=2, states=3, name="kinematic car")


@cache
def lane_change(wheelbase=3.0, speed=10.0, length=100.0, duration=10.0):
    """The lane change from (0, -2, 0) to (length, 2, 0) at ``speed`` [m/s] over ``duration``
    [s], planned by ``control.flatsys.point_to_point`` for :func:`kinematic_car`."""
    import control.flatsys as flatsys

    from ..interop.python_control import reference_from_trajectory

    trajectory = flatsys.point_to_point(
        kinematic_car(wheelbase), duration, [0.0, -2.0, 0.0], [speed, 0.0], [length, 2.0, 0.0],
        [speed, 0.0], basis=flatsys.PolyFamily(6))
    return reference_from_trajectory(trajectory, name=f"lane change at {speed:g} m/s",
                                     start=(0.0, -2.0))


@cache
def stanley_course(speed=STANLEY_SPEED):
    """The course of PythonRobotics' Stanley example at ``speed`` [m/s]: r(t) = S(speed · t),
    S the course parametrised by its arc length [m].

    The natural cubic spline through the points over their cumulative chord length (scipy's
    ``CubicSpline``, as PythonRobotics' ``calc_spline_course``) is sampled at
    :data:`COURSE_SAMPLES` parameter values, its arc length there integrated by the
    trapezoidal rule, and S is the cubic spline through those samples over that arc length.
    """
    from scipy.integrate import cumulative_trapezoid
    from scipy.interpolate import CubicSpline

    points = np.array(COURSE_POINTS)
    chords = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    chord_spline = CubicSpline(chords, points, bc_type="natural", axis=0)
    u = np.linspace(0.0, chords[-1], COURSE_SAMPLES)
    arc = cumulative_trapezoid(np.hypot(*chord_spline(u, 1).T), u, initial=0.0)
    spline = CubicSpline(arc, chord_spline(u), bc_type="natural", axis=0)
    splines = [spline] + [spline.derivative(k) for k in range(1, 4)]

    def derivatives(time, order):
        s = speed * np.asarray(time, dtype=float)
        values = [speed**k * (splines[k](s) if k < 4 else np.zeros(s.shape + (2,)))
                  for k in range(order + 1)]
        return np.moveaxis(np.array(values), -1, 1)

    def position(time):
        return tuple(float(c) for c in spline(speed * time))

    course = Reference("stanley course", 2, derivatives, position, start=(0.0, 0.0))
    course.length = float(arc[-1])
    return course


@cache
def figure_eight(omega, amplitude=20.0):
    """The lemniscate of Gerono r = (A sin ωt, A sin ωt cos ωt), ``omega`` [rad/s],
    ``amplitude`` A [m]."""
    phase = omega * t
    return Reference.from_expressions(
        [amplitude * sp.sin(phase), amplitude * sp.sin(phase) * sp.cos(phase)],
        name=f"figure eight at ω = {omega:g} rad/s")


@cache
def circle(radius=15.0, speed=6.0):
    """The circle r = R (sin ωt, 1 - cos ωt), ω = speed / R, counterclockwise from the
    origin heading +x; ``radius`` [m], ``speed`` [m/s]."""
    omega = sp.nsimplify(speed / radius)
    return Reference.from_expressions(
        [radius * sp.sin(omega * t), radius * (1 - sp.cos(omega * t))],
        name=f"circle of {radius:g} m at {speed:g} m/s")


def _paper_task(name, reference):
    start = reference.start
    return Task(name, bicycle_model, reference, PAPER_DURATION,
                (float(start[0]), float(start[1]), math.pi / 2, 1.0, 0.0), 20.0, LIMITS)


def _build():
    car = bicycle_model.with_parameters(l=3.0)
    stanley_car = bicycle_model.with_parameters(l=2.9)
    course = stanley_course()
    eights = {"figure-eight-slow": 0.2, "figure-eight-fast": 0.35}
    tasks = [_paper_task("sine", sine()), _paper_task("spiral", spiral()),
             Task("lane-change", car, lane_change(), 10.0, (0.0, -2.0, 0.0, 10.0, 0.0), 0.0,
                  LIMITS),
             Task("stanley-course", stanley_car, course, math.floor(course.length / STANLEY_SPEED),
                  offset_start(stanley_car, course, 1.0), 5.0, LIMITS)]
    for name, omega in eights.items():
        reference = figure_eight(omega)
        tasks.append(Task(name, bicycle_model, reference, 2 * math.pi / omega,
                          offset_start(bicycle_model, reference, 1.0), 5.0, LIMITS))
    return {task.name: task for task in tasks}


@cache
def tasks():
    """The scored tasks by name (built on first use: planning the lane change takes a
    moment)."""
    return _build()


@cache
def tuning_tasks():
    """The unscored tuning tasks: a circle of 15 m at 6 m/s for 6 s and a lane change of
    60 m at 15 m/s in 4 s (wheelbase 2 m), each started 1 m to the left of the reference."""
    ring = circle()
    change = lane_change(wheelbase=2.0, speed=15.0, length=60.0, duration=4.0)
    return (Task("tuning-circle", bicycle_model, ring, 6.0,
                 offset_start(bicycle_model, ring, 1.0), 2.0, LIMITS),
            Task("tuning-lane-change", bicycle_model, change, 4.0,
                 offset_start(bicycle_model, change, 1.0), 1.0, LIMITS))


@cache
def pythonrobotics_stanley():
    """The task "pythonrobotics-stanley": the Stanley course (:func:`stanley_course`,
    wheelbase 2.9 m) from PythonRobotics' start, (0, 5) m at 20° from standstill, steering
    limited to ±30° in its limited run; not scored with the others (:func:`tasks`). Its
    own loop, PythonRobotics' example, is
    :func:`flatnr.comparison.baselines.stanley_pr.scenario`."""
    course = stanley_course()
    return Task("pythonrobotics-stanley", bicycle_model.with_parameters(l=2.9), course,
                math.floor(course.length / STANLEY_SPEED), (0.0, 5.0, math.radians(20.0), 0.0,
                                                            0.0), 5.0,
                {"delta": LIMITS["delta"]})


def get_task(name):
    """The scored task ``name``, or "pythonrobotics-stanley" (a Task is returned as it is).

    Raises
    ------
    ParameterError
        For an unknown name, listing the known ones.
    """
    if isinstance(name, Task):
        return name
    known = {**tasks(), "pythonrobotics-stanley": pythonrobotics_stanley()}
    if not isinstance(name, str) or name not in known:
        raise ParameterError("task", f"unknown task {name!r}; use one of {', '.join(known)}")
    return known[name]
