"""flatnr's Stanley variant (the law of Hoffmann et al. 2007, steering the front axle onto
the path the front axle traces when the rear axle follows r(t)) on the dynamic bicycle, with
a speed PI.

The front axle p_f = p + l (cos θ, sin θ) is compared with the reference's front-axle path
r_f = r + l (cos θ_r, sin θ_r) (θ_r, δ_r from flatness): at the nearest point of that path
(searched in a window around the reference's current time), whose heading is
ψ_f = θ_r + δ_r (the direction the front wheel moves), the law is

    δ_cmd = wrap(ψ_f - θ) + atan2(k e, v + v_soft),

e the signed cross-track error of the front axle (> 0 when the path is to the left). On the
reference it gives δ_r exactly. PythonRobotics' Stanley instead makes the front axle follow
the course itself (its heading the course's): that law, in that example's scenario, is
:mod:`flatnr.comparison.baselines.stanley_pr`. The servo of :mod:`flatnr.comparison.baselines.loops`
turns δ_cmd into ω_δ, the speed PI gives a; the front-axle path is sampled once on a grid
(:class:`~flatnr.comparison.baselines.loops.LateralLaw`).
"""

import math

import numpy as np

from .loops import LateralLaw, wrap

CROSS_TRACK_GAIN = 4.0
"""k [1/s], chosen by :func:`flatnr.comparison.tuning.tune` on the tuning tasks."""
SOFTENING_SPEED = 0.1
"""v_soft [m/s], keeps the law finite at low speed; chosen by :func:`flatnr.comparison.tuning.tune`
(the sweep's lowest value: its score changes by less than 10 % over 0.1-0.5 m/s)."""
SPEED_PROPORTIONAL = 2.0
"""k_p of its speed PI [1/s], chosen by :func:`flatnr.comparison.tuning.tune`."""
SPEED_INTEGRAL = 1.0
"""k_i of its speed PI [1/s²], chosen by :func:`flatnr.comparison.tuning.tune`."""
ALONG_GAIN = 1.0
"""k_s of its along-track correction [1/s], chosen by :func:`flatnr.comparison.tuning.tune`."""


class Stanley(LateralLaw):
    """flatnr's Stanley variant and a speed PI commanding (a, ω_δ) (module docstring).

    Parameters
    ----------
    model, reference, dt, limits, speed_proportional, speed_integral, along_gain
        As :class:`~flatnr.comparison.baselines.loops.LateralLaw`.
    cross_track_gain : float
        k [1/s].
    softening_speed : float
        v_soft [m/s].
    """

    name = "stanley"

    DEFAULTS = {"cross_track_gain": CROSS_TRACK_GAIN, "softening_speed": SOFTENING_SPEED,
                "speed_proportional": SPEED_PROPORTIONAL, "speed_integral": SPEED_INTEGRAL,
                "along_gain": ALONG_GAIN}
    UNITS = {"cross_track_gain": "1/s", "softening_speed": "m/s"}

    def path(self, states):
        """The searched path: the front axle's positions [m] and heading ψ_f = θ_r + δ_r
        [rad], shape (3, count)."""
        l = self.wheelbase  # noqa: E741 (the wheelbase)
        return np.array([states[0] + l * np.cos(states[2]), states[1] + l * np.sin(states[2]),
                         states[2] + states[4]])

    def errors(self, state, t):
        """(heading error wrap(ψ_f - θ) [rad], cross-track error e [m]) at ``state``, ``t``."""
        l = self.wheelbase  # noqa: E741 (the wheelbase)
        front_x, front_y, headings = self.window(t)
        x_f = state[0] + l * math.cos(state[2])
        y_f = state[1] + l * math.sin(state[2])
        nearest = int(np.argmin(np.hypot(front_x - x_f, front_y - y_f)))
        heading = float(headings[nearest])
        cross = (-math.sin(heading) * (front_x[nearest] - x_f)
                 + math.cos(heading) * (front_y[nearest] - y_f))
        return wrap(heading - state[2]), cross

    def steering(self, state, t):
        """δ_cmd = wrap(ψ_f - θ) + atan2(k e, v + v_soft) [rad]."""
        heading_error, cross = self.errors(state, t)
        return heading_error + math.atan2(self.cross_track_gain * cross,
                                          max(state[3], 0.0) + self.softening_speed)
