"""The Stanley steering law (Hoffmann et al. 2007, as in PythonRobotics) on the dynamic
bicycle, with a speed PI.

The front axle p_f = p + l (cos θ, sin θ) is compared with the reference's front-axle path
r_f = r + l (cos θ_r, sin θ_r) (θ_r, δ_r from flatness): at the nearest point of that path
(searched in a window around the reference's current time), whose heading is
ψ_f = θ_r + δ_r (the direction the front wheel moves), the law is

    δ_cmd = wrap(ψ_f - θ) + atan2(k e, v + v_soft),

e the signed cross-track error of the front axle (> 0 when the path is to the left). On the
reference it gives δ_r exactly (PythonRobotics uses the path's heading, which is the same for
a path given for the front axle). The servo of :mod:`flatnr.baselines.loops` turns δ_cmd
into ω_δ, the speed PI gives a. Written by hand: no maintained library has it for a
time-parametrised reference.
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
    wrap,
)

CROSS_TRACK_GAIN = 4.0
"""k [1/s], chosen by :func:`flatnr.comparison.tune` on the tuning tasks."""
SOFTENING_SPEED = 0.1
"""v_soft [m/s], keeps the law finite at low speed; chosen by :func:`flatnr.comparison.tune`
(the sweep's lowest value: its score changes by less than 10 % over 0.1-0.5 m/s)."""
SPEED_PROPORTIONAL = 2.0
"""k_p of the speed PI [1/s]."""
SPEED_INTEGRAL = 0.5
"""k_i of the speed PI [1/s²]."""
ALONG_GAIN = 0.5
"""k_s of the along-track correction of the speed target [1/s]."""
SEARCH_BEHIND = 2.0
"""How far before the reference's current time the nearest path point is searched [s]."""
SEARCH_AHEAD = 4.0
"""How far after it [s]."""
SEARCH_SPACING = 0.02
"""Spacing of the searched path points [s]."""


class Stanley:
    """The Stanley law and a speed PI commanding (a, ω_δ).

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
    cross_track_gain : float
        k [1/s].
    softening_speed : float
        v_soft [m/s].
    speed_proportional, speed_integral, along_gain : float
        The speed PI's k_p [1/s], k_i [1/s²] and k_s [1/s] (``SpeedLoop``).
    """

    name = "stanley"

    def __init__(self, model, reference, *, dt=0.02, limits=None,
                 cross_track_gain=CROSS_TRACK_GAIN, softening_speed=SOFTENING_SPEED,
                 speed_proportional=SPEED_PROPORTIONAL, speed_integral=SPEED_INTEGRAL,
                 along_gain=ALONG_GAIN):
        self.model = check_model(model)
        self.dt, self.limits = check_period(dt), check_limits(limits)
        self.flat = FlatReference(model, reference)
        self.wheelbase = wheelbase(model)
        self.cross_track_gain = gain("cross_track_gain", cross_track_gain, "1/s")
        self.softening_speed = gain("softening_speed", softening_speed, "m/s")
        self.speed = SpeedLoop(speed_proportional, speed_integral, along_gain, self.dt,
                               self.limits)

    def reset(self, state, t=0.0):
        """Empty the speed integrator before a run."""
        self.speed.reset()

    def errors(self, state, t):
        """(heading error wrap(ψ_f - θ) [rad], cross-track error e [m]) at ``state``, ``t``."""
        l = self.wheelbase  # noqa: E741 (the wheelbase)
        _, path = self.flat.window(t, SEARCH_BEHIND, SEARCH_AHEAD, SEARCH_SPACING)
        front_x = path[0] + l * np.cos(path[2])
        front_y = path[1] + l * np.sin(path[2])
        x_f = state[0] + l * math.cos(state[2])
        y_f = state[1] + l * math.sin(state[2])
        nearest = int(np.argmin(np.hypot(front_x - x_f, front_y - y_f)))
        heading = float(path[2, nearest] + path[4, nearest])
        cross = (-math.sin(heading) * (front_x[nearest] - x_f)
                 + math.cos(heading) * (front_y[nearest] - y_f))
        return wrap(heading - state[2]), cross

    def step(self, state, t):
        """(a [m/s²], ω_δ [rad/s]) at the plant ``state`` (p_x, p_y, θ, v, δ) and time ``t``."""
        heading_error, cross = self.errors(state, t)
        delta_command = heading_error + math.atan2(self.cross_track_gain * cross,
                                                   max(state[3], 0.0) + self.softening_speed)
        x_r, u_r = self.flat.at(t)
        a = self.speed.command(state, x_r[:2], x_r[2], x_r[3], u_r[0])
        return np.array([a, steering_rate(delta_command, state[4], self.limits)])
