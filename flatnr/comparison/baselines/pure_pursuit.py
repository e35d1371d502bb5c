"""Pure pursuit (Coulter 1992, as in PythonRobotics) on the dynamic bicycle, with a speed PI.

The goal point is the first point of the reference path, searched forward from the path
point nearest the rear axle (within a window around the reference's current time), that is
at least the look-ahead distance L_d = ``lookahead_minimum`` + ``lookahead_gain`` · v from
the rear axle; the steering angle that puts the rear axle on the circle through it is
δ_cmd = atan(2 l sin α_g / L_d), α_g the goal's bearing from the heading. The servo of
:mod:`flatnr.baselines.loops` turns δ_cmd into ω_δ, the speed PI gives a. No maintained
library has a pure pursuit for a time-parametrised reference: written by hand.
"""

import math

import numpy as np

from .loops import (
    FlatReference,
    SpeedLoop,
    check_limits,
    check_model,
    check_period,
    gain,
    steering_rate,
    wheelbase,
)

LOOKAHEAD_MINIMUM = 1.0
"""L_0 [m], chosen by :func:`flatnr.comparison.tune` on the tuning tasks."""
LOOKAHEAD_GAIN = 0.3
"""k_v [s] (L_d = L_0 + k_v v), chosen by :func:`flatnr.comparison.tune`."""
SPEED_PROPORTIONAL = 2.0
"""k_p of the speed PI [1/s]."""
SPEED_INTEGRAL = 0.5
"""k_i of the speed PI [1/s²]."""
ALONG_GAIN = 0.5
"""k_s of the along-track correction of the speed target [1/s]."""
SEARCH_BEHIND = 2.0
"""How far before the reference's current time the nearest path point is searched [s]."""
SEARCH_AHEAD = 4.0
"""How far after it [s] (the goal search too)."""
SEARCH_SPACING = 0.02
"""Spacing of the searched path points [s]."""


class PurePursuit:
    """Pure pursuit steering and a speed PI commanding (a, ω_δ).

    Parameters
    ----------
    model : FlatModel
        The bicycle (``flatnr.bicycle.model``, any wheelbase).
    reference : Reference
        r(t) for the rear axle [m].
    dt : float
        The control period [s].
    limits : dict or None
        ``{"a": (low, high) [m/s²], "omega_delta": … [rad/s], "delta": … [rad]}``: the
        commands are clipped to them.
    lookahead_minimum : float
        L_0 [m].
    lookahead_gain : float
        k_v [s].
    speed_proportional, speed_integral, along_gain : float
        The speed PI's k_p [1/s], k_i [1/s²] and k_s [1/s] (``SpeedLoop``).
    """

    name = "pure-pursuit"

    def __init__(self, model, reference, *, dt=0.02, limits=None,
                 lookahead_minimum=LOOKAHEAD_MINIMUM, lookahead_gain=LOOKAHEAD_GAIN,
                 speed_proportional=SPEED_PROPORTIONAL, speed_integral=SPEED_INTEGRAL,
                 along_gain=ALONG_GAIN):
        self.model = check_model(model)
        self.dt, self.limits = check_period(dt), check_limits(limits)
        self.flat = FlatReference(model, reference)
        self.wheelbase = wheelbase(model)
        self.lookahead_minimum = gain("lookahead_minimum", lookahead_minimum, "m")
        self.lookahead_gain = gain("lookahead_gain", lookahead_gain, "s")
        self.speed = SpeedLoop(speed_proportional, speed_integral, along_gain, self.dt,
                               self.limits)

    def reset(self, state, t=0.0):
        """Empty the speed integrator before a run."""
        self.speed.reset()

    def goal(self, state, t):
        """The goal point (2,) [m] and its distance from the rear axle [m] at ``state``, ``t``
        (L_d, or more when no path point in the window is closer)."""
        times = np.arange(max(t - SEARCH_BEHIND, 0.0), t + SEARCH_AHEAD + SEARCH_SPACING / 2,
                          SEARCH_SPACING)
        path = self.flat.reference(times)
        distances = np.hypot(path[0] - state[0], path[1] - state[1])
        nearest = int(np.argmin(distances))
        lookahead = self.lookahead_minimum + self.lookahead_gain * max(state[3], 0.0)
        beyond = np.flatnonzero(distances[nearest:] >= lookahead)
        index = nearest + int(beyond[0]) if beyond.size else len(distances) - 1
        return path[:2, index], float(distances[index])

    def step(self, state, t):
        """(a [m/s²], ω_δ [rad/s]) at the plant ``state`` (p_x, p_y, θ, v, δ) and time ``t``."""
        goal, distance = self.goal(state, t)
        bearing = math.atan2(goal[1] - state[1], goal[0] - state[0]) - state[2]
        delta_command = math.atan2(2 * self.wheelbase * math.sin(bearing), distance)
        x_r, u_r = self.flat.at(t)
        a = self.speed.command(state, x_r[:2], x_r[2], x_r[3], u_r[0])
        return np.array([a, steering_rate(delta_command, state[4], self.limits)])
