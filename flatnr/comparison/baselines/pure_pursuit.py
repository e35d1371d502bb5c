"""Pure pursuit (Coulter 1992, as in PythonRobotics) on the dynamic bicycle, with a speed PI.

The goal point is the first point of the reference path, searched forward from the path
point nearest the rear axle (within a window around the reference's current time), that is
at least the look-ahead distance L_d = ``lookahead_minimum`` + ``lookahead_gain`` · v from
the rear axle; the steering angle that puts the rear axle on the circle through it is
δ_cmd = atan(2 l sin α_g / L_d), α_g the goal's bearing from the heading. The servo of
:mod:`flatnr.comparison.baselines.loops` turns δ_cmd into ω_δ, the speed PI gives a; the path is
sampled once on a grid (:class:`~flatnr.comparison.baselines.loops.LateralLaw`). No
maintained library has a pure pursuit for a time-parametrised reference: written by hand.
"""

import math

import numpy as np

from .loops import LateralLaw

LOOKAHEAD_MINIMUM = 1.0
"""L_0 [m], chosen by :func:`flatnr.comparison.tuning.tune` on the tuning tasks."""
LOOKAHEAD_GAIN = 0.3
"""k_v [s] (L_d = L_0 + k_v v), chosen by :func:`flatnr.comparison.tuning.tune`."""
SPEED_PROPORTIONAL = 4.0
"""k_p of its speed PI [1/s], chosen by :func:`flatnr.comparison.tuning.tune`."""
SPEED_INTEGRAL = 1.0
"""k_i of its speed PI [1/s²], chosen by :func:`flatnr.comparison.tuning.tune`."""
ALONG_GAIN = 1.0
"""k_s of its along-track correction [1/s], chosen by :func:`flatnr.comparison.tuning.tune`."""


class PurePursuit(LateralLaw):
    """Pure pursuit steering and a speed PI commanding (a, ω_δ).

    Parameters
    ----------
    model, reference, dt, limits, speed_proportional, speed_integral, along_gain
        As :class:`~flatnr.comparison.baselines.loops.LateralLaw`.
    lookahead_minimum : float
        L_0 [m].
    lookahead_gain : float
        k_v [s].
    """

    name = "pure-pursuit"

    DEFAULTS = {"lookahead_minimum": LOOKAHEAD_MINIMUM, "lookahead_gain": LOOKAHEAD_GAIN,
                "speed_proportional": SPEED_PROPORTIONAL, "speed_integral": SPEED_INTEGRAL,
                "along_gain": ALONG_GAIN}
    UNITS = {"lookahead_minimum": "m", "lookahead_gain": "s"}

    def path(self, states):
        """The searched path: the reference positions (2, count) [m]."""
        return states[:2]

    def goal(self, state, t):
        """The goal point (2,) [m] and its distance from the rear axle [m] at ``state``, ``t``
        (L_d, or more when no path point in the window is closer)."""
        path = self.window(t)
        distances = np.hypot(path[0] - state[0], path[1] - state[1])
        nearest = int(np.argmin(distances))
        lookahead = self.lookahead_minimum + self.lookahead_gain * max(state[3], 0.0)
        beyond = np.flatnonzero(distances[nearest:] >= lookahead)
        index = nearest + int(beyond[0]) if beyond.size else len(distances) - 1
        return path[:, index], float(distances[index])

    def steering(self, state, t):
        """δ_cmd = atan(2 l sin α_g / L_d) [rad] towards :meth:`goal`."""
        goal, distance = self.goal(state, t)
        bearing = math.atan2(goal[1] - state[1], goal[0] - state[0]) - state[2]
        return math.atan2(2 * self.wheelbase * math.sin(bearing), distance)
