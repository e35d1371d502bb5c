"""PythonRobotics' Stanley law (PathTracking/stanley_controller, Hoffmann et al. 2007): the
front axle follows the course itself. The baseline "stanley-pr", and that example's own
scenario (:func:`scenario`).

At the course point nearest the front axle p_f = p + l (cos θ, sin θ) (the search never
goes back along the course), with the course's heading ψ there,

    δ = wrap(ψ - θ) + atan2(k e_fa, v),   e_fa = (p_f - c) · (sin θ, -cos θ),

e_fa the course point's offset projected on the front axle (:func:`steering`, as their
``stanley_control``/``calc_target_index``), k = :data:`CROSS_TRACK_GAIN`, their 0.5.
flatnr's own variant (:mod:`flatnr.comparison.baselines.stanley`) steers the front axle
onto the path the front axle traces when the rear axle follows r(t) instead.

In the comparison's loop (:class:`PythonRoboticsStanley`) the course is the reference's
path, sampled on the grid of the lateral laws, and δ goes through the servo, with the
speed PI giving a, as for every steering-angle law. :func:`scenario` is their example
instead: the course of :data:`flatnr.comparison.tasks.COURSE_POINTS` sampled every 0.1
of its chord-length parameter (their ``calc_spline_course``), their kinematic bicycle
stepped every 0.1 s with δ set directly and clipped to ±30°, a P speed loop to 30 km/h,
from (0, 5) m at 20° and standstill, run until the target reaches the course's end.
"""

import math

import numpy as np

from .loops import SEARCH_BEHIND, LateralLaw, wrap

CROSS_TRACK_GAIN = 0.5
"""k [1/s], PythonRobotics' ``k``."""
SPEED_GAIN = 1.0
"""Their P speed loop's ``Kp`` [1/s] (:func:`scenario`)."""
STEP = 0.1
"""Their time step ``dt`` [s] (:func:`scenario`)."""
COURSE_SPACING = 0.1
"""Their course's sampling ``ds`` [m of chord length] (:func:`scenario`)."""
MAXIMUM_STEERING = math.radians(30.0)
"""Their ``max_steer`` [rad]."""
MAXIMUM_TIME = 100.0
"""Their ``max_simulation_time`` [s]."""
SCORED_AFTER = 5.0
"""The scenario's errors are taken from this time on [s]."""


def steering(front, theta, v, course, last, gain):
    """PythonRobotics' Stanley steering angle.

    Parameters
    ----------
    front : (float, float)
        The front axle's position [m].
    theta, v : float
        Heading [rad] and speed [m/s].
    course : numpy.ndarray, shape (3, count)
        The course's points [m] and headings [rad].
    last : int
        The previous target index (the search never goes back).
    gain : float
        k [1/s].

    Returns
    -------
    delta : float
        [rad], not clipped.
    index : int
        The target index.
    error : float
        e_fa [m].
    """
    dx, dy = front[0] - course[0], front[1] - course[1]
    index = max(int(np.argmin(np.hypot(dx, dy))), last)
    error = dx[index] * math.sin(theta) - dy[index] * math.cos(theta)
    return wrap(course[2, index] - theta) + math.atan2(gain * error, v), index, error


class PythonRoboticsStanley(LateralLaw):
    """PythonRobotics' Stanley law and a speed PI commanding (a, ω_δ) (module docstring).

    Parameters
    ----------
    cross_track_gain : float
        PythonRobotics' k [1/s] (their 0.5 by default).
    model, reference, dt, limits, speed_proportional, speed_integral, along_gain
        As :class:`~flatnr.comparison.baselines.loops.LateralLaw`.
    """

    name = "stanley-pr"
    DEFAULTS = {"cross_track_gain": CROSS_TRACK_GAIN}
    UNITS = {"cross_track_gain": "1/s"}

    def reset(self, state, t=0.0):
        """Empty the speed integrator; the course search starts again."""
        super().reset(state, t)
        self._last = 0

    def path(self, states):
        """The course: the reference positions [m] and headings θ_r [rad], shape (3, count)."""
        return states[:3]

    def steering(self, state, t):
        """δ of :func:`steering` on the course around ``t`` [rad]."""
        l = self.wheelbase  # noqa: E741 (the wheelbase)
        course = self.window(t)
        first = self._path.first(t - SEARCH_BEHIND)
        front = (state[0] + l * math.cos(state[2]), state[1] + l * math.sin(state[2]))
        delta, index, _ = steering(front, state[2], state[3], course,
                                   max(self._last - first, 0), self.cross_track_gain)
        self._last = first + index
        return delta


def course_samples(points=None, spacing=COURSE_SPACING):
    """Their course: the natural cubic splines x(s), y(s) through ``points`` over the
    cumulative chord length s, sampled every ``spacing`` (their ``calc_spline_course``);
    shape (3, count): x, y [m] and the heading atan2(y', x') [rad]."""
    from scipy.interpolate import CubicSpline

    from ..tasks import COURSE_POINTS

    points = np.array(COURSE_POINTS if points is None else points, dtype=float)
    chords = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    spline = CubicSpline(chords, points, bc_type="natural", axis=0)
    s = np.arange(0.0, chords[-1], spacing)
    position, tangent = spline(s).T, spline(s, 1).T
    return np.vstack([position, np.arctan2(tangent[1], tangent[0])])


def scenario(gain=CROSS_TRACK_GAIN, *, wheelbase=2.9, speed=30 / 3.6):
    """PythonRobotics' Stanley example, run here (module docstring).

    Returns
    -------
    dict
        ``end_time`` [s] (when the target reached the course's end, or
        :data:`MAXIMUM_TIME`), ``reached`` (bool), ``mean_cross_track_error`` and
        ``max_cross_track_error`` [m]: of ‖e_fa‖ at the steps from :data:`SCORED_AFTER`
        on; ``t`` [s], ``states`` (count, 4): x, y [m], yaw [rad], v [m/s] at each step.
    """
    course = course_samples()
    x, y, yaw, v = 0.0, 5.0, math.radians(20.0), 0.0
    time, index = 0.0, 0
    last = course.shape[1] - 1
    front = (x + wheelbase * math.cos(yaw), y + wheelbase * math.sin(yaw))
    _, index, _ = steering(front, yaw, v, course, 0, gain)
    times, states, errors = [0.0], [(x, y, yaw, v)], []
    while MAXIMUM_TIME >= time and last > index:
        acceleration = SPEED_GAIN * (speed - v)
        front = (x + wheelbase * math.cos(yaw), y + wheelbase * math.sin(yaw))
        delta, index, error = steering(front, yaw, v, course, index, gain)
        errors.append((time, abs(error)))
        delta = min(max(delta, -MAXIMUM_STEERING), MAXIMUM_STEERING)
        x += v * math.cos(yaw) * STEP
        y += v * math.sin(yaw) * STEP
        yaw = wrap(yaw + v / wheelbase * math.tan(delta) * STEP)
        v += acceleration * STEP
        time += STEP
        times.append(time)
        states.append((x, y, yaw, v))
    scored = np.array([error for at, error in errors if at >= SCORED_AFTER - 1e-9])
    return {"end_time": time, "reached": bool(last <= index),
            "mean_cross_track_error": float(np.mean(scored)),
            "max_cross_track_error": float(np.max(scored)),
            "t": np.array(times), "states": np.array(states)}
