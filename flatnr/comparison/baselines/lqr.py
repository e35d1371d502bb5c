"""Time-varying LQR on the bicycle linearised along the reference (python-control's dlqr).

At each control step t the model ẋ = f(x, u) (``flatnr.bicycle.model``'s dynamics, its
sympy Jacobians lambdified once) is linearised at the reference state and input
(x_r(t), u_r(t)) from flatness (:class:`flatnr.baselines.loops.FlatReference`), discretised
exactly for the zero-order hold of the control period (``scipy.linalg.expm`` of the
augmented matrix), and ``control.dlqr`` gives the gain K(t) of the infinite-horizon
problem of that frozen linearisation; the command is u = u_r(t) - K(t) (x - x_r(t)), with
the heading error wrapped to [-π, π) and the command clipped to the limits. No schedule is
precomputed: the gain is recomputed every step (it is part of the timed step).
"""

import numpy as np
import scipy.linalg
import sympy as sp

from ...errors import require_number
from .base import Baseline, gain
from .loops import FlatReference, clip_inputs, wrap

POSITION_WEIGHT = 10000.0
"""Q entries of p_x and p_y [1/m²], chosen by :func:`flatnr.comparison.tune` (the sweep's
largest, with :data:`STEERING_RATE_WEIGHT`: along q_p / r_ω = 10 the score levels off, it
differs by 0.3 % from q_p = 1000, r_ω = 100)."""
HEADING_WEIGHT = 1.0
"""Q entry of θ [1/rad²]."""
SPEED_WEIGHT = 1.0
"""Q entry of v [s²/m²]."""
STEERING_WEIGHT = 0.1
"""Q entry of δ [1/rad²]."""
ACCELERATION_WEIGHT = 1.0
"""R entry of a [s⁴/m²]."""
STEERING_RATE_WEIGHT = 1000.0
"""R entry of ω_δ [s²/rad²], chosen by :func:`flatnr.comparison.tune`."""


class LQR(Baseline):
    """Time-varying discrete LQR commanding (a, ω_δ) around the flat reference.

    Parameters
    ----------
    model, reference, dt, limits
        As :class:`~flatnr.comparison.baselines.base.Baseline` (dt is also the
        discretisation step); the command is clipped to the limits (a steering rate that
        would push δ past its limit is set to 0).
    position_weight, heading_weight, speed_weight, steering_weight : float
        Q = diag(q_p, q_p, q_θ, q_v, q_δ), units 1/m², 1/rad², s²/m², 1/rad².
    acceleration_weight, steering_rate_weight : float
        R = diag(r_a, r_ω), units s⁴/m², s²/rad² (> 0).
    """

    name = "lqr"

    DEFAULTS = {"position_weight": POSITION_WEIGHT, "heading_weight": HEADING_WEIGHT,
                "speed_weight": SPEED_WEIGHT, "steering_weight": STEERING_WEIGHT,
                "acceleration_weight": ACCELERATION_WEIGHT,
                "steering_rate_weight": STEERING_RATE_WEIGHT}

    def setup(self):
        """Check the weights; lambdify the Jacobians."""
        model, gains = self.model, self.gains
        self.flat = FlatReference(model, self.reference)
        q_p = gain("position_weight", gains["position_weight"], "1/m²")
        self.Q = np.diag([q_p, q_p, gain("heading_weight", gains["heading_weight"], "1/rad²"),
                          gain("speed_weight", gains["speed_weight"], "s²/m²"),
                          gain("steering_weight", gains["steering_weight"], "1/rad²")])
        self.R = np.diag([require_number("acceleration_weight", gains["acceleration_weight"],
                                         "give an R weight > 0 [s⁴/m²]"),
                          require_number("steering_rate_weight", gains["steering_rate_weight"],
                                         "give an R weight > 0 [s²/rad²]")])
        arguments = [*model.states, *model.inputs]
        n, m = len(model.states), len(model.inputs)
        dynamics = sp.Matrix(model.dynamics)
        jacobian_x = dynamics.jacobian(model.states)
        jacobian_u = dynamics.jacobian(model.inputs)
        self._jacobian_x = model.numeric.expression(sp.Matrix(list(jacobian_x)), arguments)
        self._jacobian_u = model.numeric.expression(sp.Matrix(list(jacobian_u)), arguments)
        self._n, self._m = n, m

    def linearisation(self, t):
        """(x_r, u_r, A_d, B_d) at time ``t``: the reference and the zero-order-hold
        discretisation of ∂f/∂x, ∂f/∂u there."""
        x_r, u_r = self.flat.at(t)
        values = [*x_r, *u_r]
        n, m = self._n, self._m
        augmented = np.zeros((n + m, n + m))
        augmented[:n, :n] = self._jacobian_x(*values).reshape(n, n)
        augmented[:n, n:] = self._jacobian_u(*values).reshape(n, m)
        discrete = scipy.linalg.expm(augmented * self.dt)
        return x_r, u_r, discrete[:n, :n], discrete[:n, n:]

    def gain(self, t):
        """The LQR gain K(t), shape (2, 5), and the reference (x_r, u_r) at ``t``."""
        import control

        x_r, u_r, A, B = self.linearisation(t)
        K, _, _ = control.dlqr(A, B, self.Q, self.R)
        return np.asarray(K), x_r, u_r

    def step(self, state, t):
        """(a [m/s²], ω_δ [rad/s]) at the plant ``state`` (p_x, p_y, θ, v, δ) and time ``t``."""
        K, x_r, u_r = self.gain(t)
        error = np.asarray(state, dtype=float) - x_r
        error[2] = wrap(error[2])
        command = clip_inputs(u_r - K @ error, self.limits)
        if self.limits is not None and "delta" in self.limits:
            low, high = self.limits["delta"]
            if (state[4] >= high and command[1] > 0) or (state[4] <= low and command[1] < 0):
                command[1] = 0.0
        return command

