"""CommonRoad's single-track model with tyre forces (ST) as a plant for the flat bicycle.

The plant is ``vehiclemodels.vehicle_dynamics_st`` with the BMW 320i parameters
(``parameters_vehicle2``). Its state is x = (s_x, s_y, δ, v, ψ, ψ̇, β): the centre of
gravity [m], the steering angle [rad], the speed of the centre of gravity [m/s], the yaw
[rad], the yaw rate [rad/s] and the slip angle at the centre of gravity [rad]; its inputs
are (v_δ, a_long): the steering rate [rad/s] and the longitudinal acceleration [m/s²].
ST clips its inputs to the vehicle's limits itself (and switches to a kinematic model below
0.1 m/s).

The controller model is the flat dynamic bicycle of §IV-B (:mod:`flatnr.models.bicycle`; state
(p_x, p_y, θ, v, δ), inputs (a, ω_δ), flat output the rear axle) with the wheelbase
l = l_f + l_r of the vehicle (:func:`controller_model`). :func:`measure` maps the ST state
to the bicycle's state: the rear axle is l_r behind the centre of gravity along the
heading ψ, and its speed along the heading is v cos β (exact: the yaw rate moves the rear
axle across the heading only); :func:`actuate` passes the bicycle's (a, ω_δ) to ST as
(v_δ, a_long) = (ω_δ, a), which neglects d/dt cos β (small at small steering).

A loop in plain Python: ``u = ...`` from ``measure(x)``, then
``x = x + dt * dynamics(t, x, actuate(u))``.
"""

from functools import cache

import numpy as np

from ..errors import ParameterError, require_number

STATE_NAMES = ("s_x", "s_y", "delta", "v", "psi", "psi_dot", "beta")
"""The components of the ST state, in CommonRoad's order."""
INPUT_NAMES = ("omega_delta", "a")
"""The ST inputs in CommonRoad's order (v_δ, a_long), by flatnr's names."""


@cache
def parameters():
    """The BMW 320i parameters of CommonRoad (``parameters_vehicle2``)."""
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2

    return parameters_vehicle2()


def wheelbase():
    """l = l_f + l_r [m] of the vehicle (front and rear axle from the centre of gravity)."""
    p = parameters()
    return float(p.a + p.b)


def rear_length():
    """l_r [m]: the rear axle's distance behind the centre of gravity."""
    return float(parameters().b)


def limits():
    """The vehicle's limits in flatnr's names: ``{name: (low, high)}``.

    ``delta`` [rad] and ``v`` [m/s] are states of the bicycle, ``omega_delta`` [rad/s]
    and ``a`` [m/s²] its inputs. ST lowers the positive acceleration limit to
    a_max v_switch / v above v_switch (its engine power limit), not stated here.
    """
    p = parameters()
    return {"delta": (float(p.steering.min), float(p.steering.max)),
            "omega_delta": (float(p.steering.v_min), float(p.steering.v_max)),
            "a": (-float(p.longitudinal.a_max), float(p.longitudinal.a_max)),
            "v": (float(p.longitudinal.v_min), float(p.longitudinal.v_max))}


def controller_model():
    """The flat bicycle of §IV-B with l = :func:`wheelbase` (a :class:`flatnr.FlatModel`)."""
    from . import bicycle

    return bicycle.model.with_parameters(l=wheelbase())


def _vector(name, value, size, columns=True):
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, f"give {size} numbers, got {value!r}") from None
    if array.shape[:1] != (size,) or (not columns and array.ndim != 1):
        shapes = f"shape ({size},) or ({size}, N)" if columns else f"shape ({size},)"
        raise ParameterError(name, f"give {size} components ({shapes}), got shape "
                                   f"{array.shape}")
    return array


def dynamics(t, x, u):
    """ẋ = f(t, x, u) of the ST model (time-invariant: ``t`` is not used).

    Parameters
    ----------
    t : float
        Time [s].
    x : array_like, shape (7,)
        The ST state (:data:`STATE_NAMES`).
    u : array_like, shape (2,)
        (v_δ [rad/s], a_long [m/s²]), clipped by ST to the limits.

    Returns
    -------
    numpy.ndarray, shape (7,)
    """
    from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st

    x, u = _vector("x", x, 7, columns=False), _vector("u", u, 2, columns=False)
    return np.array(vehicle_dynamics_st(list(x), list(u), parameters()), dtype=float)


def measure(x):
    """The bicycle state (p_x, p_y, θ, v, δ) of the ST state ``x``.

    Parameters
    ----------
    x : array_like, shape (7,) or (7, N)

    Returns
    -------
    numpy.ndarray, shape (5,) or (5, N)
        The rear axle [m], the heading ψ [rad], the rear axle's speed v cos β [m/s] and the
        steering angle [rad].
    """
    s_x, s_y, delta, v, psi, _, beta = _vector("x", x, 7)
    l_r = rear_length()
    return np.array([s_x - l_r * np.cos(psi), s_y - l_r * np.sin(psi), psi, v * np.cos(beta),
                     delta])


def initial_state(p_x, p_y, theta, v, delta):
    """The ST state at the bicycle state (p_x, p_y, θ, v, δ), with the slip angle and yaw
    rate of the kinematic model (tan β = l_r tan δ / l, ψ̇ = v tan δ / l): the inverse of
    :func:`measure` in steady kinematic motion.

    Returns
    -------
    numpy.ndarray, shape (7,)

    Raises
    ------
    ParameterError
        For a value that is not a finite number, or δ outside the vehicle's steering range.
    """
    p_x, p_y, theta, v = (require_number(name, value, "give a finite number", positive=False)
                          for name, value in (("p_x", p_x), ("p_y", p_y), ("theta", theta),
                                              ("v", v)))
    low, high = limits()["delta"]
    delta = require_number("delta", delta, "give the steering angle [rad]", positive=False)
    if not low <= delta <= high:
        raise ParameterError("delta", f"{delta:g} rad is outside the vehicle's steering range "
                                      f"[{low:g}, {high:g}] rad; give a steering angle in it")
    length, l_r = wheelbase(), rear_length()
    beta = np.arctan(l_r * np.tan(delta) / length)
    speed = v / np.cos(beta)
    return np.array([p_x + l_r * np.cos(theta), p_y + l_r * np.sin(theta), delta, speed, theta,
                     v * np.tan(delta) / length, beta], dtype=float)


def actuate(u):
    """The ST input (v_δ, a_long) of the bicycle's input ``u`` = (a, ω_δ) (flatnr's order).

    Returns
    -------
    numpy.ndarray, shape (2,) or (2, N)
    """
    a, omega_delta = _vector("u", u, 2)
    return np.array([omega_delta, a])
