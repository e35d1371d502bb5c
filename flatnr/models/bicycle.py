"""The dynamic bicycle of §IV-B, eq. (bicycle): declaration and the paper's closed forms."""

import sympy as sp

from ..symbols import T, alpha, flat_output_derivatives, reference_ahead, rotation
from ..system.model import FlatModel

p_x, p_y, theta, delta, a = sp.symbols("p_x p_y theta delta a", real=True)
v = sp.Symbol("v", positive=True)
omega_delta = sp.Symbol("omega_delta", real=True)
l = sp.Symbol("l", positive=True)  # noqa: E741 (the paper's wheelbase)

(y_1, y_2), (dy_1, dy_2), (ddy_1, ddy_2), (dddy_1, dddy_2) = flat_output_derivatives(2, 3)

_speed = sp.sqrt(dy_1**2 + dy_2**2)
_acceleration = (dy_1 * ddy_1 + dy_2 * ddy_2) / _speed
_q = ddy_2 * dy_1 - ddy_1 * dy_2
_q_dot = dddy_2 * dy_1 - dddy_1 * dy_2


def paper_predictor():
    """The Taylor predictor printed at the end of §IV-B."""
    return sp.Matrix([
        p_x + T * v * sp.cos(theta)
        + T**2 / 2 * (a * sp.cos(theta) - v**2 / l * sp.sin(theta) * sp.tan(delta)),
        p_y + T * v * sp.sin(theta)
        + T**2 / 2 * (a * sp.sin(theta) + v**2 / l * sp.cos(theta) * sp.tan(delta)),
    ])


PRINTED_BRACKET = sp.Matrix([T * v + T**2 / 2 * a, sp.sin(delta) * sp.cos(delta)])
"""The bracket subtracted inside eq. (dynbicycleNRflat), as printed."""
PRINTED_EXTRA = sp.Matrix([v**3 / l * sp.tan(delta) ** 2,
                           -3 * a / v * sp.cos(delta) * sp.sin(delta)])
"""The additional terms of eq. (dynbicycleNRflat), as printed, rows [ȧ, ω_δ]."""


def paper_controls(*, clockwise=True, error="prediction", bracket=PRINTED_BRACKET,
                   extra=PRINTED_EXTRA):
    """Eq. (dynbicycleNRflat) for [ȧ; ω_δ], returned as u̇_d = [ω_δ, ȧ].

    [ȧ; ω_δ] = 2α/T² (diag(1, l cos²δ / v²) R^{-1}(θ) e - bracket) + extra.
    Read literally by default: R(θ) clockwise, e = r(t+T) - ŷ(t+T) (eq. controller)
    with :func:`paper_predictor`, bracket and extra as printed. ``error="position"``
    takes e = r(t+T) - p(t).
    """
    r_ahead = reference_ahead(2)
    p = sp.Matrix([p_x, p_y])
    e = r_ahead - (paper_predictor() if error == "prediction" else p)
    gain = sp.diag(1, l * sp.cos(delta) ** 2 / v**2) * rotation(theta, clockwise=clockwise).inv()
    a_dot, omega_value = 2 * alpha / T**2 * (gain * e - bracket) + extra
    return sp.Matrix([omega_value, a_dot])


CORRECTIONS = {
    "clockwise": False,
    "error": "position",
    "bracket": sp.Matrix([T * v + T**2 / 2 * a, T**2 / 2 * sp.sin(delta) * sp.cos(delta)]),
    "extra": sp.Matrix([v**3 / l**2 * sp.tan(delta) ** 2,
                        -3 * a / v * sp.cos(delta) * sp.sin(delta)]),
}
"""The reading and corrections of eq. (dynbicycleNRflat) under which it equals "flat"."""

def declare(name, wheelbase, parameters):
    """The bicycle of eq. (bicycle) with the wheelbase ``wheelbase`` (a sympy expression of
    the ``parameters``, ``{symbol: (value, unit)}``) and its Φ (§IV-B): the state
    (p_x, p_y, θ, v, δ), the inputs (a, ω_δ) and the flat output (p_x, p_y)."""
    return FlatModel(
        name,
        states=(p_x, p_y, theta, v, delta),
        inputs=(a, omega_delta),
        dynamics=(v * sp.cos(theta), v * sp.sin(theta), v / wheelbase * sp.tan(delta), a,
                  omega_delta),
        flat_output=(p_x, p_y),
        parametrisation={
            p_x: y_1,
            p_y: y_2,
            theta: sp.atan2(dy_2, dy_1),
            v: _speed,
            delta: sp.atan(wheelbase * _q / _speed**3),
            a: _acceleration,
            omega_delta: wheelbase * _speed * (_q_dot * _speed**2 - 3 * _q * _acceleration
                                               * _speed) / (_speed**6 + wheelbase**2 * _q**2),
        },
        parameters=parameters,
        output_units=("m", "m"),
    )


model = declare("bicycle", l, {l: (2.0, "m")})
