"""A unicycle towing an on-axle trailer, as a flat model.

The tractor (x, y, θ) is a unicycle (ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω); the trailer's
axle, at the distance d behind the hitch on the tractor's axle, has heading θ₁ with
θ̇₁ = (v/d) sin(θ - θ₁) (Rouchon, Fliess, Lévine & Martin, "Flatness, motion planning and
trailer systems", CDC 1993; python-control's ``examples/kincar-flatsys.py`` treats the
tractor alone). The trailer's axle (x - d cos θ₁, y - d sin θ₁) is a flat output.

Declared with the tractor's inputs (v, ω) the orders of Φ of the inputs are 2 and 3,
which sum to 5 for 4 states: no dynamic extension fits §III-C's construction
(:func:`with_tractor_inputs` raises). With the trailer's speed v₁ = v cos(θ - θ₁) as
input instead (a static change of inputs, invertible off the jackknife ‖θ - θ₁‖ = π/2)
the orders are 1 and 3: v₁ is extended twice, k = 1 (:data:`model`).
"""

import sympy as sp

from ..system.model import FlatModel

x, y, theta, theta_1, omega = sp.symbols("x y theta theta_1 omega", real=True)
v, v_1 = sp.symbols("v v_1", positive=True)
d = sp.Symbol("d", positive=True)
PARAMETERS = {d: (1.0, "m")}
"""The hitch length d [m]."""
FLAT_OUTPUT = [x - d * sp.cos(theta_1), y - d * sp.sin(theta_1)]
"""The trailer's axle [m]."""


def dynamics(speed):
    """``f(x, u)`` with the tractor's speed v [m/s] given as an expression."""
    return [speed * sp.cos(theta), speed * sp.sin(theta), omega,
            speed / d * sp.sin(theta - theta_1)]


def trailer_speed_dynamics():
    """``f(x, u)`` with the trailer's speed v₁ = v cos(θ - θ₁) [m/s] as input: the tractor
    moves with the trailer's velocity v₁ (cos θ₁, sin θ₁) plus the hitch's rotation
    d θ̇₁ (-sin θ₁, cos θ₁), θ̇₁ = (v₁/d) tan(θ - θ₁) (the same vector field as
    :func:`dynamics` at v = v₁ / cos(θ - θ₁), in a form whose derivatives need no
    trigonometric simplification)."""
    turn = sp.tan(theta - theta_1)
    return [v_1 * (sp.cos(theta_1) - turn * sp.sin(theta_1)),
            v_1 * (sp.sin(theta_1) + turn * sp.cos(theta_1)), omega, v_1 / d * turn]


model = FlatModel("unicycle with trailer", states=[x, y, theta, theta_1], inputs=[v_1, omega],
                  dynamics=trailer_speed_dynamics(), flat_output=FLAT_OUTPUT,
                  parameters=PARAMETERS, output_units=("m", "m"))
"""Inputs: the trailer's speed v₁ [m/s] and the tractor's turn rate ω [rad/s]; flatnr
derives Φ."""


def with_tractor_inputs():
    """The declaration with the tractor's inputs (v, ω), which no extension fits.

    Raises
    ------
    ParameterError
        Always, naming ``inputs``: the orders of Φ of (v, ω) are 2 and 3, which sum to 5,
        but there are 4 states (Assumption 4 of §III-C); the derivation finds them before
        solving for Φ.
    """
    return FlatModel("unicycle with trailer (v, omega)", states=model.states,
                     inputs=[v, omega], dynamics=dynamics(v), flat_output=FLAT_OUTPUT,
                     parameters=PARAMETERS)
