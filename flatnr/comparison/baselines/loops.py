"""What the classic lateral laws share: the reference state from flatness, the path on a
grid, the speed PI and the steering servo (the comparison's common rules), and their base
class :class:`LateralLaw`.

Every baseline commands the dynamic bicycle's inputs (a, ω_δ) (§IV-B): a lateral law that
gives a steering angle δ_cmd is turned into ω_δ by the first-order servo
ω_δ = (δ_cmd - δ)/τ_δ (:data:`SERVO_TIME_CONSTANT`, the same τ_δ for every such law),
and a speed PI gives a. The reference state and inputs along r(t) come from flatness:
z_r = Φ(w) (``model.numeric.phi``) and u̇_d from ``model.chain.u_d_dot_flat``, the model
inputs from ``model.numeric.inputs``, not from hand formulas.
"""

import math

import numpy as np

from ...errors import ParameterError
from ...symbols import flat_output_derivatives
from .base import Baseline, check_reference, gain

SERVO_TIME_CONSTANT = 0.05
"""τ_δ [s] of the steering servo ω_δ = (δ_cmd - δ)/τ_δ shared by the steering-angle laws."""
SPEED_PROPORTIONAL = 2.0
"""k_p of the speed PI [1/s], set by hand (pure pursuit and Stanley tune their own)."""
SPEED_INTEGRAL = 0.5
"""k_i of the speed PI [1/s²], set by hand."""
ALONG_GAIN = 0.5
"""k_s of the along-track correction of the speed target [1/s], set by hand."""
SEARCH_BEHIND = 2.0
"""How far before the reference's current time the nearest path point is searched [s]."""
SEARCH_AHEAD = 4.0
"""How far after it [s] (the goal search too)."""
SEARCH_SPACING = 0.02
"""Spacing of the searched path points [s]: the path is sampled at j · spacing, j >= 0."""
PATH_CHUNK = 20.0
"""The reference is sampled this much further [s] each time a run needs more of it."""


def wheelbase(model):
    """The wheelbase l [m] of ``model`` (its parameter named ``l``)."""
    values = {symbol.name: value for symbol, value in model.parameter_values.items()}
    if "l" not in values:
        raise ParameterError("model", "the model has no wheelbase parameter l")
    return float(values["l"])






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
        Checked limits (:func:`flatnr.comparison.baselines.base.check_limits`).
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


class Samples:
    """Values of the reference on the grid j · ``spacing`` (j >= 0), computed in chunks of
    :data:`PATH_CHUNK` as a run reaches them and then sliced: what a law reads at every step
    is evaluated once per grid time, not once per step.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(times)`` → array of shape (rows, len(times)).
    spacing : float
        The grid's spacing [s].
    angle : int, optional
        A row holding an unwrapped angle [rad]: each chunk is moved by the multiple of 2π
        that continues the one before.
    """

    def __init__(self, evaluate, spacing, *, angle=None):
        self.evaluate, self.spacing, self.angle = evaluate, spacing, angle
        self.values = None

    def index(self, time):
        """The grid index of ``time`` [s], or None when ``time`` is not on the grid."""
        index = round(time / self.spacing)
        return index if index >= 0 and abs(index * self.spacing - time) <= 1e-9 * max(
            abs(time), 1.0) else None

    def span(self, first, last):
        """The values at grid indices ``first`` … ``last`` (inclusive), shape (rows, count)."""
        have = 0 if self.values is None else self.values.shape[1]
        if last >= have:
            count = max(last + 1, have + round(PATH_CHUNK / self.spacing))
            more = self.evaluate(np.arange(have, count) * self.spacing)
            if self.values is not None and self.angle is not None:
                more[self.angle] += 2 * math.pi * round(
                    (self.values[self.angle, -1] - more[self.angle, 0]) / (2 * math.pi))
            self.values = more if self.values is None else np.hstack([self.values, more])
        return self.values[:, first: last + 1]

    def first(self, time):
        """The index of the first grid time at or after ``time`` [s] (0 before 0)."""
        return max(math.ceil(time / self.spacing - 1e-9), 0)

    def window(self, time, behind, ahead):
        """The values at the grid times in [``time`` - ``behind``, ``time`` + ``ahead``]."""
        return self.span(self.first(time - behind),
                         math.floor((time + ahead) / self.spacing + 1e-9))


class LateralLaw(Baseline):
    """A law that steers the front wheel to an angle δ_cmd along a path, with the speed PI
    giving a: the base of pure pursuit and Stanley.

    The path a law searches (:meth:`path`, rows of its choice) and the reference state and
    input the speed PI follows are sampled on grids (:class:`Samples`): the path every
    :data:`SEARCH_SPACING`, the reference at the control instants j · dt (another time is
    evaluated directly). ``step`` is then the law's search in a window of
    :data:`SEARCH_BEHIND` before to :data:`SEARCH_AHEAD` after the reference's current time,
    the servo (:func:`steering_rate`) and the speed PI (:class:`SpeedLoop`).

    Parameters
    ----------
    model, reference, dt, limits
        As :class:`~flatnr.comparison.baselines.base.Baseline`; the commands are clipped to
        the limits.
    speed_proportional, speed_integral, along_gain : float
        The speed PI's k_p [1/s], k_i [1/s²] and k_s [1/s] (:class:`SpeedLoop`).
    """

    DEFAULTS = {"speed_proportional": SPEED_PROPORTIONAL, "speed_integral": SPEED_INTEGRAL,
                "along_gain": ALONG_GAIN}
    UNITS = {}
    """The law's own gains (of :attr:`DEFAULTS`) and their units: each a number >= 0, set as
    an attribute of that name."""

    def setup(self):
        """Check the gains; the speed PI; the grids of the path and the reference."""
        for name, unit in self.UNITS.items():
            setattr(self, name, gain(name, self.gains[name], unit))
        self.flat = FlatReference(self.model, self.reference)
        self.wheelbase = wheelbase(self.model)
        self.speed = SpeedLoop(self.gains["speed_proportional"], self.gains["speed_integral"],
                               self.gains["along_gain"], self.dt, self.limits)
        self._path = Samples(lambda times: self.path(self.flat.states(times)), SEARCH_SPACING)
        self._along = Samples(lambda times: np.vstack(self.flat.at(times)), self.dt)

    def path(self, states):
        """The rows of the searched path from the reference states (5, count)."""
        return states

    def window(self, t):
        """The path (:meth:`path`'s rows) at the grid times around ``t`` [s]."""
        return self._path.window(t, SEARCH_BEHIND, SEARCH_AHEAD)

    def steering(self, state, t):
        """The steering angle δ_cmd [rad] at the plant ``state`` and time ``t``."""
        raise NotImplementedError(f"{type(self).__name__} has no steering law")

    def reset(self, state, t=0.0):
        """Empty the speed integrator before a run."""
        self.speed.reset()

    def step(self, state, t):
        """(a [m/s²], ω_δ [rad/s]) at the plant ``state`` (p_x, p_y, θ, v, δ) and time ``t``."""
        delta_command = self.steering(state, t)
        index = self._along.index(t)
        if index is None:
            x_r, u_r = self.flat.at(t)
            p_x, p_y, theta_r, v_r, a_r = x_r[0], x_r[1], x_r[2], x_r[3], u_r[0]
        else:
            p_x, p_y, theta_r, v_r, _, a_r, _ = self._along.span(index, index)[:, 0]
        a = self.speed.command(state, (p_x, p_y), theta_r, v_r, a_r)
        return np.array([a, steering_rate(delta_command, state[4], self.limits)])
