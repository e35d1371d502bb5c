"""The kinematic car of python-control's ``examples/kincar.py``, declared for flatnr.

State (x, y, θ): the position of the rear axle [m] and the heading [rad]; inputs the
speed v [m/s] of the rear axle and the front-wheel steering angle δ [rad]:

    ẋ = v cos θ,  ẏ = v sin θ,  θ̇ = v tan δ / l,

with the wheelbase l = 3 m (the example's ``wheelbase`` default). The flat output is the
rear-axle position (x, y), as in the example. Φ is not declared: flatnr derives it
(θ = atan2(ẏ, ẋ), v = ‖(ẋ, ẏ)‖, δ from the curvature; :mod:`flatnr.system.derivation`), extends
v once and finds the chain order k = 0 with z = (x, y, θ, v) split into x_d = (x, y) and
u_d = (θ, v), so every NR controller of §III applies; the controls are u̇_d = (θ̇, v̇)
(§III, §III-C). v is declared positive: the car drives forward (the example's
``dir = 'f'``), which picks the branch of Φ.
"""

import sympy as sp

from ..system.model import FlatModel

x, y, theta, delta = sp.symbols("x y theta delta", real=True)
v = sp.Symbol("v", positive=True)
l = sp.Symbol("l", positive=True)  # noqa: E741 (the example's wheelbase)

model = FlatModel(
    "kinematic car",
    states=(x, y, theta),
    inputs=(v, delta),
    dynamics=(v * sp.cos(theta), v * sp.sin(theta), v / l * sp.tan(delta)),
    flat_output=(x, y),
    parameters={l: (3.0, "m")},
    output_units=("m", "m"),
)
"""The kinematic car, wheelbase l = 3 m (python-control's ``kincar``)."""
