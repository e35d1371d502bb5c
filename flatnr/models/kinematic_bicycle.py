"""The rear-axle kinematic bicycle of the safety scenarios (:mod:`flatnr.safety`).

State (p_x, p_y, θ, v, δ): the rear-axle position [m], the heading [rad], the speed of
the rear axle [m/s] and the front steering angle [rad]; inputs the acceleration a
[m/s²] and the steering rate ω_δ [rad/s]:

    ṗ_x = v cos θ,  ṗ_y = v sin θ,  θ̇ = v tan δ / (l_f + l_r),  v̇ = a,  δ̇ = ω_δ.

It is the model of §IV-B (eq. bicycle, :mod:`flatnr.bicycle`) with the wheelbase split
at the centre of gravity, l = l_f + l_r, as the MATLAB code of the safety scenarios
declares it (front and rear lengths 1.4 m and 1.6 m). The flat output is the rear-axle
position y = (p_x, p_y); Φ is the bicycle's with l = l_f + l_r (k = 1: ỹ = (y, ẏ),
ν = ÿ, the controls u̇_d = (ω_δ, ȧ)).
"""

import sympy as sp

from ..symbols import flat_output_derivatives
from ..system.model import FlatModel

p_x, p_y, theta, delta, a = sp.symbols("p_x p_y theta delta a", real=True)
v = sp.Symbol("v", positive=True)
omega_delta = sp.Symbol("omega_delta", real=True)
l_f = sp.Symbol("l_f", positive=True)
l_r = sp.Symbol("l_r", positive=True)

(y_1, y_2), (dy_1, dy_2), (ddy_1, ddy_2), (dddy_1, dddy_2) = flat_output_derivatives(2, 3)

_wheelbase = l_f + l_r
_speed = sp.sqrt(dy_1**2 + dy_2**2)
_acceleration = (dy_1 * ddy_1 + dy_2 * ddy_2) / _speed
_q = ddy_2 * dy_1 - ddy_1 * dy_2
"""ẏ × ÿ = v² θ̇: the speed squared times the turn rate."""
_q_dot = dddy_2 * dy_1 - dddy_1 * dy_2

model = FlatModel(
    "kinematic bicycle",
    states=(p_x, p_y, theta, v, delta),
    inputs=(a, omega_delta),
    dynamics=(v * sp.cos(theta), v * sp.sin(theta), v / _wheelbase * sp.tan(delta), a,
              omega_delta),
    flat_output=(p_x, p_y),
    parametrisation={
        p_x: y_1,
        p_y: y_2,
        theta: sp.atan2(dy_2, dy_1),
        v: _speed,
        delta: sp.atan(_wheelbase * _q / _speed**3),
        a: _acceleration,
        omega_delta: _wheelbase * _speed * (_q_dot * _speed**2 - 3 * _q * _acceleration * _speed)
        / (_speed**6 + _wheelbase**2 * _q**2),
    },
    parameters={l_f: (1.4, "m"), l_r: (1.6, "m")},
)
"""The rear-axle kinematic bicycle, l_f = 1.4 m (front axle to centre of gravity) and
l_r = 1.6 m (centre of gravity to rear axle)."""
