"""What the classic lateral laws share: the plant's names, the limits, the reference state
from flatness, the speed PI and the steering servo (the comparison's common rules).

Every baseline commands the dynamic bicycle's inputs (a, ω_δ) (§IV-B): a lateral law that
gives a steering angle δ_cmd is turned into ω_δ by the first-order servo
ω_δ = (δ_cmd - δ)/τ_δ (:data:`SERVO_TIME_CONSTANT`, the same τ_δ for every such law),
and a speed PI gives a. The reference state and inputs along r(t) come from flatness:
z_r = Φ(w) (``model.numeric.phi``) and u̇_d from ``model.chain.u_d_dot_flat``, the model
inputs from ``model.numeric.inputs``, not from hand formulas.
"""

import math

import numpy as np

from ...errors import ParameterError, require_number
from ...symbols import flat_output_derivatives

STATES = ("p_x", "p_y", "theta", "v", "delta")
"""The plant state the baselines read: rear-axle position [m], heading [rad], speed [m/s],
steering angle [rad]."""
INPUTS = ("a", "omega_delta")
"""The plant inputs they command: acceleration [m/s²], steering rate [rad/s]."""
LIMIT_NAMES = ("a", "omega_delta", "delta")
"""The keys of a ``limits`` dictionary."""
SERVO_TIME_CONSTANT = 0.05
"""τ_δ [s] of the steering servo ω_δ = (δ_cmd - δ)/τ_δ shared by the steering-angle laws."""


def check_model(model):
    """``model`` if it has the bicycle's states and inputs, else ParameterError."""
    from ...system.model import FlatModel

    if not isinstance(model, FlatModel):
        raise ParameterError("model", f"give a flatnr.FlatModel with the bicycle's states, got "
                                      f"{model!r}")
    states = tuple(s.name for s in model.states)
    inputs = tuple(u.name for u in model.inputs)
    if states != STATES or inputs != INPUTS:
        raise ParameterError("model", f"give a model with states {STATES} and inputs "
                                      f"{INPUTS} (flatnr.bicycle.model), got {states} and "
                                      f"{inputs}")
    return model


def wheelbase(model):
    """The wheelbase l [m] of ``model`` (its parameter named ``l``)."""
    values = {symbol.name: value for symbol, value in model.parameter_values.items()}
    if "l" not in values:
        raise ParameterError("model", "the model has no wheelbase parameter l")
    return float(values["l"])


def check_limits(limits):
    """``limits`` as ``{name: (low, high)}`` of floats (names of :data:`LIMIT_NAMES`, any
    subset), or None.

    Raises
    ------
    ParameterError
        For an unknown name or a pair that is not two finite numbers with low < high.
    """
    if limits is None:
        return None
    if not isinstance(limits, dict):
        raise ParameterError("limits", f"give a dict {{name: (low, high)}} with names of "
                                       f"{LIMIT_NAMES}, or None; got {limits!r}")
    checked = {}
    for name, pair in limits.items():
        if name not in LIMIT_NAMES:
            raise ParameterError("limits", f"unknown limit {name!r}; use {LIMIT_NAMES}")
        try:
            low, high = pair
        except (TypeError, ValueError):
            raise ParameterError("limits", f"limits[{name!r}] must be a pair (low, high), got "
                                           f"{pair!r}") from None
        low = require_number(f"limits[{name!r}]", low, "give finite bounds", positive=False)
        high = require_number(f"limits[{name!r}]", high, "give finite bounds", positive=False)
        if not low < high:
            raise ParameterError("limits", f"limits[{name!r}] needs low < high, got "
                                           f"({low}, {high})")
        checked[name] = (float(low), float(high))
    return checked


def check_reference(reference, m):
    """``reference`` if it is a :class:`flatnr.Reference` of ``m`` components, else
    ParameterError naming ``reference``."""
    from ...system.references import Reference

    if not isinstance(reference, Reference) or reference.m != m:
        raise ParameterError("reference", f"give a flatnr.Reference with {m} components (the "
                                          f"flat output), e.g. flatnr.get_reference('sine'), "
                                          f"got {reference!r}")
    return reference


def clip(value, limits, name):
    """``value`` clipped to ``limits[name]`` (unchanged without that limit)."""
    if limits is None or name not in limits:
        return value
    low, high = limits[name]
    return min(max(value, low), high)


def clip_inputs(inputs, limits):
    """The command (a, ω_δ) clipped to the limits, shape (2,)."""
    return np.array([clip(float(inputs[0]), limits, "a"),
                     clip(float(inputs[1]), limits, "omega_delta")])


def wrap(angle):
    """``angle`` [rad] wrapped to [-π, π)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


class FlatReference:
    """The reference state and inputs along r(t), from the flatness of ``model``.

    ``at(time)`` returns the state x_r (p_x, p_y, θ, v, δ) and the inputs u_r (a, ω_δ) at
    one time or an array of times: w = (r, ṙ, …, r^(k+1)) gives z_r = Φ(w)
    (``chain.phi``), r^(k+2) with it gives u̇_d (``chain.u_d_dot_flat``), and the inputs
    recovered from z_r and u̇_d (``chain.recovered``, as ``model.numeric.inputs``); each
    lambdified once by ``model.numeric.expression``.
    """

    def __init__(self, model, reference):
        chain = model.chain
        check_reference(reference, chain.m)
        if reference.m != chain.m:
            raise ParameterError("reference", f"give a reference with {chain.m} components "
                                              f"(the flat output), got {reference.m}")
        self.model, self.reference, self.chain = model, reference, chain
        self.order = chain.k + 2
        numeric = model.numeric
        self._phi = numeric.expression(chain.phi, list(chain.w))
        arguments = [*chain.w, *flat_output_derivatives(chain.m, self.order)[-1]]
        self._rates = numeric.expression(chain.u_d_dot_flat, arguments)
        self._inputs = numeric.expression([chain.recovered.get(u, u) for u in model.inputs],
                                          [*chain.z, *chain.controls])
        self._states = len(model.states)

    def at(self, time):
        """``(x_r, u_r)``: shapes (5,) and (2,) for a float ``time`` [s], (5, N) and (2, N)
        for N times."""
        flag = self.reference.derivatives(time, self.order)
        flag = flag.reshape((flag.shape[0] * flag.shape[1],) + flag.shape[2:])
        z = self._phi(*flag[: len(self.chain.w)])
        rates = self._rates(*flag)
        return z[: self._states], self._inputs(*z, *rates)

    def states(self, time):
        """x_r alone (Φ of w, without the inputs): shape (5,) or (5, N) as :meth:`at`."""
        flag = self.reference.derivatives(time, self.order - 1)
        flag = flag.reshape((flag.shape[0] * flag.shape[1],) + flag.shape[2:])
        return self._phi(*flag)[: self._states]

    def window(self, time, behind, ahead, spacing):
        """Times ``time - behind … time + ahead`` [s] every ``spacing`` [s] (not before 0)
        and the reference states there, shape (5, N): the stretch of the path a
        path-following law searches."""
        times = np.arange(max(time - behind, 0.0), time + ahead + spacing / 2, spacing)
        return times, self.states(times)


class SpeedLoop:
    """The speed PI with an along-track correction that every lateral law here uses.

    v_target = v_r + ``along_gain`` · e_s, with e_s = t_r · (r(t) - p) the position error
    along the reference's heading t_r = (cos θ_r, sin θ_r) (the metrics compare p with r at
    the same time, so the speed loop keeps the vehicle level with r(t));
    a = a_r + ``proportional`` · (v_target - v) + ``integral`` · ∫(v_target - v) dt, clipped
    to the a limits, with conditional integration (the integral stops while a is clipped).

    Parameters
    ----------
    proportional : float
        k_p [1/s].
    integral : float
        k_i [1/s²].
    along_gain : float
        k_s [1/s].
    dt : float
        The control period [s].
    limits : dict or None
        Checked limits (:func:`check_limits`).
    """

    def __init__(self, proportional, integral, along_gain, dt, limits):
        self.proportional = gain("speed_proportional", proportional, "1/s")
        self.integral = gain("speed_integral", integral, "1/s²")
        self.along_gain = gain("along_gain", along_gain, "1/s")
        self.dt, self.limits = dt, limits
        self.accumulated = 0.0

    def reset(self):
        """Empty the integrator."""
        self.accumulated = 0.0

    def command(self, state, position, theta_r, v_r, a_r):
        """a [m/s²] at the plant ``state`` for the reference position, heading [rad], speed
        [m/s] and acceleration [m/s²] at the same time."""
        along = (math.cos(theta_r) * (position[0] - state[0])
                 + math.sin(theta_r) * (position[1] - state[1]))
        error = v_r + self.along_gain * along - state[3]
        wanted = a_r + self.proportional * error + self.integral * self.accumulated
        applied = clip(wanted, self.limits, "a")
        if applied == wanted:
            self.accumulated += error * self.dt
        return applied


def steering_rate(delta_command, delta, limits):
    """ω_δ = (δ_cmd - δ)/τ_δ [rad/s] with δ_cmd clipped to the δ limits and ω_δ to its own."""
    delta_command = clip(delta_command, limits, "delta")
    return clip((delta_command - delta) / SERVO_TIME_CONSTANT, limits, "omega_delta")


def gain(name, value, unit):
    """``value`` as a float >= 0; ParameterError naming ``name`` otherwise."""
    number = require_number(name, value, f"give a gain >= 0 [{unit}]", positive=False)
    if number < 0:
        raise ParameterError(name, f"must be >= 0, got {value!r} (a gain in {unit})")
    return number


def check_period(dt):
    """The control period ``dt`` [s], checked."""
    return require_number("dt", dt, "give the control period in s (> 0)")
