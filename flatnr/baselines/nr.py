"""Flat NR (§III, eq. closed-loop-controller) as a controller with the baselines' interface.

Each control step evaluates the law u̇_d = (δ̇, ȧ) of ``model.controllers`` ("flat" by
default), lambdified once by ``model.numeric.expression`` (the expressions of
``model.numeric.controls``), at z = (x, a), with a this controller's own integral of ȧ
(the extended input of the dynamic extension, §III), and commands (a, ω_δ = δ̇); a is
then advanced by forward Euler over the control period. With limits, a and ω_δ are
clipped and so is the integral of ȧ (it stays inside the a limits).
"""

import numpy as np

from ..errors import require_number
from .loops import check_limits, check_model, check_period, clip, clip_inputs

ALPHA = 30.0
"""α [1/s], chosen by :func:`flatnr.comparison.tune` on the tuning tasks (the paper's is 30)."""
HORIZON = 0.4
"""T [s], chosen by :func:`flatnr.comparison.tune` (the paper's is 0.8)."""


class NewtonRaphson:
    """Flat NR tracking commanding (a, ω_δ) every control period.

    Parameters
    ----------
    model : FlatModel
        The bicycle (:data:`flatnr.bicycle.model`, any wheelbase).
    reference : Reference
        r(t) for the rear axle [m].
    dt : float
        The control period [s] (< T).
    limits : dict or None
        ``{"a": (low, high) [m/s²], "omega_delta": … [rad/s], "delta": … [rad]}``.
    alpha : float
        The speedup α > 0 [1/s].
    T : float
        The prediction horizon [s], > dt.
    controller : str
        The NR law of ``model.controllers`` ("flat": eq. closed-loop-controller).
    """

    name = "nr"

    def __init__(self, model, reference, *, dt=0.02, limits=None, alpha=ALPHA, T=HORIZON,
                 controller="flat"):
        self.model = check_model(model)
        self.dt, self.limits = check_period(dt), check_limits(limits)
        self.reference = reference
        self.alpha = require_number("alpha", alpha, "the speedup must be positive")
        self.T = require_number("T", T, "the prediction horizon must be positive")
        self.controller = model.controllers.check(controller)
        self._law = model.numeric.expression(model.controllers[controller],
                                             model.numeric.loop_arguments)
        self.acceleration = 0.0

    def reset(self, state, t=0.0):
        """Start the integral of ȧ at a = 0 (the paper's a0)."""
        self.acceleration = 0.0

    def step(self, state, t):
        """(a [m/s²], ω_δ [rad/s]) at the plant ``state`` (p_x, p_y, θ, v, δ) and time ``t``."""
        z = np.array([*state, self.acceleration], dtype=float)
        ahead = self.reference.derivatives(t + self.T, 0)[0]
        delta_rate, acceleration_rate = self._law(*z, *ahead, self.alpha, self.T)
        command = clip_inputs([self.acceleration, float(delta_rate)], self.limits)
        self.acceleration = clip(self.acceleration + float(acceleration_rate) * self.dt,
                                 self.limits, "a")
        return command
