"""The kinematic unicycle of §IV-A, eq. (unicycle): declaration and the paper's closed form."""

import sympy as sp

from ..symbols import T, alpha, flat_output_derivatives, reference_ahead, rotation
from ..system.model import FlatModel

p_x, p_y, theta = sp.symbols("p_x p_y theta", real=True)
v = sp.Symbol("v", positive=True)
omega = sp.Symbol("omega", real=True)

(y_1, y_2), (dy_1, dy_2), (ddy_1, ddy_2) = flat_output_derivatives(2, 2)


def paper_predictor():
    """The predictor printed in §IV-A: ŷ(t+T) = p + T v [cos θ, sin θ]."""
    return sp.Matrix([p_x + T * v * sp.cos(theta), p_y + T * v * sp.sin(theta)])


def paper_controls(*, clockwise=True, error="prediction"):
    """The printed [v̇; ω] = α/T diag(1, 1/v) R^{-1}(θ) e + [-αv; 0] (§IV-A), as u̇_d = [ω, v̇].

    Read literally by default: R(θ) a clockwise rotation and e = r(t+T) - ŷ(t+T)
    (eq. controller) with :func:`paper_predictor`. ``clockwise=False`` takes R
    counterclockwise; ``error="position"`` takes e = r(t+T) - p(t).
    """
    r_ahead = reference_ahead(2)
    p = sp.Matrix([p_x, p_y])
    e = r_ahead - (paper_predictor() if error == "prediction" else p)
    v_dot, omega_value = (alpha / T * sp.diag(1, 1 / v) * rotation(theta, clockwise=clockwise).inv()
                          * e + sp.Matrix([-alpha * v, 0]))
    return sp.Matrix([omega_value, v_dot])


CORRECTIONS = {"clockwise": False, "error": "position"}
"""The reading of §IV-A's formula under which it equals the "flat" controller."""

model = FlatModel(
    "unicycle",
    states=(p_x, p_y, theta),
    inputs=(v, omega),
    dynamics=(v * sp.cos(theta), v * sp.sin(theta), omega),
    flat_output=(p_x, p_y),
    parametrisation={
        p_x: y_1,
        p_y: y_2,
        theta: sp.atan2(dy_2, dy_1),
        v: sp.sqrt(dy_1**2 + dy_2**2),
        omega: (ddy_2 * dy_1 - dy_2 * ddy_1) / (dy_1**2 + dy_2**2),
    },
    output_units=("m", "m"),
)
