"""The planar quadrotor (PVTOL) of python-control's ``examples/pvtol.py``, as a flat model.

The vehicle (python-control's ``pvtol``, after Åström & Murray, *Feedback Systems*, 2nd
ed.): position (x, y), pitch θ, mass m, inertia J, the thrust vectoring arm r; the force
F₁ along the body's x axis and the thrust F₂ along its y axis, damping c,

    m ẍ = F₁ cos θ - F₂ sin θ - c ẋ,   m ÿ = F₁ sin θ + F₂ cos θ - m g - c ẏ,   J θ̈ = r F₁.

Without damping (c = 0) it is flat with the centre of oscillation
(x - ε sin θ, y + ε cos θ), ε = J/(m r), as flat output. Declared with python-control's
inputs (F₁, F₂), the orders of Φ of the inputs sum to 7 for 6 states and no dynamic
extension fits §III-C's construction (:func:`with_python_control_inputs` raises). With the
thrust per mass at the centre of oscillation, f = F₂/m - ε θ̇² (a static change of
inputs), the orders are 4 and 2: f is extended twice and the chain has k = 2 (:data:`model`).
With damping (c > 0) the vehicle is only approximately flat: :func:`damped_plant` gives it
as a plant for :func:`flatnr.simulate`'s ``plant=``.
"""

import numpy as np
import sympy as sp

from ..conditions.plants import Plant
from ..system.model import FlatModel

x, y, theta, xdot, ydot, thetadot, F_1, F_2 = sp.symbols(
    "x y theta xdot ydot thetadot F_1 F_2", real=True)
f = sp.Symbol("f", positive=True)
m, J, r, g = sp.symbols("m J r g", positive=True)
EPSILON = J / (m * r)
"""ε, the height of the centre of oscillation above the centre of mass [m]."""
PARAMETERS = {m: (4.0, "kg"), J: (0.0475, "kg m^2"), r: (0.25, "m"), g: (9.8, "m/s^2")}
"""python-control's values."""
DAMPING = 0.05
"""python-control's estimated damping factor c [N s/m]."""


def dynamics(thrust, damping=0):
    """``f(x, u)`` with the thrust F₂ given as an expression and damping c [N s/m]."""
    return [xdot, ydot, thetadot,
            (F_1 * sp.cos(theta) - thrust * sp.sin(theta) - damping * xdot) / m,
            (F_1 * sp.sin(theta) + thrust * sp.cos(theta) - damping * ydot) / m - g,
            r * F_1 / J]


FLAT_OUTPUT = [x - EPSILON * sp.sin(theta), y + EPSILON * sp.cos(theta)]
"""The centre of oscillation [m]."""

model = FlatModel("planar quadrotor", states=[x, y, theta, xdot, ydot, thetadot],
                  inputs=[F_1, f], dynamics=dynamics(m * (f + EPSILON * thetadot**2)),
                  flat_output=FLAT_OUTPUT, parameters=PARAMETERS, output_units=("m", "m"))
"""Inputs F₁ [N] and f = F₂/m - ε θ̇² [m/s²]; flatnr derives Φ."""


def with_python_control_inputs():
    """The declaration with python-control's inputs (F₁, F₂) [N], which no extension fits.

    Raises
    ------
    ParameterError
        Always, naming ``inputs``: the orders of Φ of (F₁, F₂) are 4 and 3, which sum to
        7, but there are 6 states (Assumption 4 of §III-C); the derivation finds them
        before solving for Φ.
    """
    return FlatModel("planar quadrotor (F_1, F_2)", states=model.states, inputs=[F_1, F_2],
                     dynamics=dynamics(F_2), flat_output=FLAT_OUTPUT, parameters=PARAMETERS)


def damped_plant(x0, *, damping=DAMPING):
    """The quadrotor with damping c as a :class:`flatnr.conditions.plants.Plant` driven by (F₁, f).

    Parameters
    ----------
    x0 : array_like, shape (6,)
        The plant's initial state (x, y, θ, ẋ, ẏ, θ̇) [m, m, rad, m/s, m/s, rad/s].
    damping : float
        c [N s/m], >= 0 (python-control's estimate by default).

    Returns
    -------
    flatnr.plants.Plant
        Its input is the controller's (F₁, f); it applies F₂ = m (f + ε θ̇²) from its own
        θ̇ (python-control's input clipping is not applied).

    Raises
    ------
    ParameterError
        For a negative or non-finite damping, or a bad x0.
    """
    from ..errors import ParameterError, require_number

    c = require_number("damping", damping, "give c [N s/m], >= 0", positive=False)
    if c < 0:
        raise ParameterError("damping", f"must be >= 0, got {damping!r}")
    values = {symbol: value for symbol, (value, _) in PARAMETERS.items()}
    field = sp.lambdify([x, y, theta, xdot, ydot, thetadot, F_1, f],
                        sp.Matrix(dynamics(m * (f + EPSILON * thetadot**2), c)).subs(values),
                        "numpy")

    def vector_field(time, state, inputs):
        return np.ravel(field(*state, *inputs))

    return Plant(vector_field, x0, name=f"planar quadrotor, c = {c:g} N s/m")
