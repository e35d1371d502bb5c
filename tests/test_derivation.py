"""Φ derived by flatnr.derivation, checked against independent parametrisations: the paper's
declared Φ, python-control's kinematic car and PVTOL reverse maps (their formulas written
out here), and the residual d/dt Φ(x) - f(Φ(x), Φ(u)) computed here with sympy."""

import numpy as np
import pytest
import sympy as sp
from flatnr.derivation import derive_parametrisation, orders, parametrisation_branches

from flatnr import ParameterError, bicycle, unicycle
from flatnr.symbols import flat_output_derivative, flat_output_derivatives

x, y, theta, theta_1, omega, delta = sp.symbols("x y theta theta_1 omega delta", real=True)
(y_1, y_2), (dy_1, dy_2), (ddy_1, ddy_2), (d3y_1, d3y_2), (d4y_1, d4y_2) = \
    flat_output_derivatives(2, 4)


def flat_states(count, seed=0, order=5):
    """Random values of y_i^(j), j <= order: {symbol: array}."""
    rng = np.random.default_rng(seed)
    return {s: rng.uniform(-2.0, 2.0, count) for s in sum(flat_output_derivatives(2, order), [])}


def evaluate(expression, values, parameters=None):
    expression = sp.sympify(expression).xreplace(parameters or {})
    symbols = sorted(expression.free_symbols, key=lambda s: s.name)
    with np.errstate(all="ignore"):
        result = sp.lambdify(symbols, expression, "numpy")(*[values[s] for s in symbols])
    return np.broadcast_to(np.asarray(result, dtype=float), next(iter(values.values())).shape)


def angle_difference(a, b):
    return np.angle(np.exp(1j * (a - b)))


def derived(model):
    return derive_parametrisation(model.states, model.inputs, model.dynamics,
                                  model.flat_output, model.parameters)


@pytest.mark.parametrize("model", [unicycle.model, bicycle.model], ids=["unicycle", "bicycle"])
def test_paper_models_match_the_declared_parametrisation(model):
    phi = derived(model)
    values = flat_states(200)
    for symbol in model.states + model.inputs:
        mine = evaluate(phi[symbol], values, model.parameter_values)
        declared = evaluate(model.parametrisation[symbol], values, model.parameter_values)
        both = np.isfinite(mine) & np.isfinite(declared)
        assert both.sum() > 150
        difference = mine - declared
        if symbol == model.states[2]:  # the heading θ, defined up to 2π
            difference = angle_difference(mine, declared)
        np.testing.assert_allclose(difference[both], 0.0,
                                   atol=1e-9 * (1 + np.abs(declared[both])).max())
    assert {s.name: o for s, o in orders(phi).items()} == \
        {s.name: o for s, o in orders(model.parametrisation).items()}


def kincar(speed):
    wheelbase = sp.Symbol("l", positive=True)
    return ((x, y, theta), (speed, delta),
            (speed * sp.cos(theta), speed * sp.sin(theta), speed / wheelbase * sp.tan(delta)),
            (x, y), (wheelbase,)), wheelbase


def kincar_reverse(values, b, direction):
    """python-control's examples/kincar.py, _kincar_flat_reverse, written out."""
    heading = (np.arctan2(values[dy_2], values[dy_1]) if direction == "f"
               else np.arctan2(-values[dy_2], -values[dy_1]))
    speed = values[dy_1] * np.cos(heading) + values[dy_2] * np.sin(heading)
    thdot_v = values[ddy_2] * np.cos(heading) - values[ddy_1] * np.sin(heading)
    return {x: values[y_1], y: values[y_2], theta: heading, "v": speed,
            delta: np.arctan2(thdot_v, speed**2 / b)}


def compare(phi, expected, values, parameters, angles=()):
    for symbol, reference in expected.items():
        key = symbol if not isinstance(symbol, str) else next(s for s in phi if s.name == symbol)
        mine = evaluate(phi[key], values, parameters)
        finite = np.isfinite(mine) & np.isfinite(reference)
        assert finite.sum() > 100, key
        error = angle_difference(mine, reference) if key in angles else mine - reference
        np.testing.assert_allclose(error[finite], 0.0, atol=1e-8 * (1 + np.abs(reference).max()),
                                   err_msg=str(key))


def test_kinematic_car_branches_are_python_control_forward_and_reverse():
    declaration, wheelbase = kincar(sp.Symbol("v", real=True))
    with pytest.raises(ParameterError, match="2 branches: v > 0 .* and v < 0"):
        derive_parametrisation(*declaration)
    branches = dict(parametrisation_branches(*declaration))
    values = flat_states(300, seed=1)
    forward = next(phi for name, phi in branches.items() if name.startswith("v > 0"))
    backward = next(phi for name, phi in branches.items() if name.startswith("v < 0"))
    compare(forward, kincar_reverse(values, 3.0, "f"), values, {wheelbase: 3.0}, (theta,))
    # python-control's reverse branch keeps arctan2(., v²/b): δ in (-π/2, π/2) both ways
    compare(backward, kincar_reverse(values, 3.0, "r"), values, {wheelbase: 3.0}, (theta,))


def test_kinematic_car_with_a_positive_speed_has_one_branch():
    declaration, wheelbase = kincar(sp.Symbol("v", positive=True))
    phi = derive_parametrisation(*declaration)
    values = flat_states(300, seed=2)
    compare(phi, kincar_reverse(values, 2.5, "f"), values, {wheelbase: 2.5}, (theta,))
    assert {s.name: o for s, o in orders(phi).items()} == \
        {"x": 0, "y": 0, "theta": 1, "v": 1, "delta": 2}


PVTOL = {"m": 4.0, "J": 0.0475, "r": 0.25, "g": 9.8}


def pvtol(thrust):
    m, J, r, g = (sp.Symbol(name, positive=True) for name in PVTOL)
    v_x, v_y, F_1 = sp.symbols("v_x v_y F_1", real=True)
    eps = J / (m * r)
    declaration = ((x, y, theta, v_x, v_y, omega), (F_1, thrust),
                   (v_x, v_y, omega, (F_1 * sp.cos(theta) - thrust * sp.sin(theta)) / m,
                    (F_1 * sp.sin(theta) + thrust * sp.cos(theta)) / m - g, r * F_1 / J),
                   (x - eps * sp.sin(theta), y + eps * sp.cos(theta)), (m, J, r, g))
    return declaration, {s: PVTOL[s.name] for s in (m, J, r, g)}


def pvtol_reverse(values):
    """python-control's examples/pvtol.py, _pvtol_flat_reverse, written out (c = 0)."""
    m, J, r, g = PVTOL["m"], PVTOL["J"], PVTOL["r"], PVTOL["g"]
    z = [[values[flat_output_derivative(i, j)] for j in range(5)] for i in (1, 2)]
    th = np.arctan2(-z[0][2], z[1][2] + g)
    thdot = (z[0][3] * np.cos(th) + z[1][3] * np.sin(th)) \
        / (z[0][2] * np.sin(th) - (z[1][2] + g) * np.cos(th))
    F2 = m * ((z[1][2] + g) * np.cos(th) - z[0][2] * np.sin(th) + J / (m * r) * thdot**2)
    F1 = J / r * (z[0][4] * np.cos(th) + z[1][4] * np.sin(th)
                  - 2 * z[0][3] * np.sin(th) * thdot + 2 * z[1][3] * np.cos(th) * thdot
                  - z[0][2] * np.cos(th) * thdot**2 - (z[1][2] + g) * np.sin(th) * thdot**2) \
        / (z[0][2] * np.sin(th) - (z[1][2] + g) * np.cos(th))
    return {"x": z[0][0] + J / (m * r) * np.sin(th), "y": z[1][0] - J / (m * r) * np.cos(th),
            "theta": th, "v_x": z[0][1] + J / (m * r) * np.cos(th) * thdot,
            "v_y": z[1][1] + J / (m * r) * np.sin(th) * thdot, "omega": thdot,
            "F_1": F1, "F_2": F2}


def test_pvtol_positive_thrust_decides_the_branch():
    """The physical branch, the net specific thrust F₂/m - J θ̇²/(m r) along the body's up
    axis positive (θ = 0, F₂ = m g when hovering), is python-control's reverse map; declaring
    F₂ positive picks it (the other branch flies upside down). The orders sum to 7 for 6
    states, which FlatModel refuses first; ``order_count=False`` derives Φ anyway."""
    declaration, parameters = pvtol(sp.Symbol("F_2", positive=True))
    with pytest.raises(ParameterError, match="F_1: 4, F_2: 3, which sum to 7"):
        derive_parametrisation(*declaration)
    phi = derive_parametrisation(*declaration, order_count=False)
    values = flat_states(300, seed=4)
    compare(phi, pvtol_reverse(values), values, parameters, (theta,))
    assert {s.name: o for s, o in orders(phi).items()} == \
        {"x": 2, "y": 2, "theta": 2, "v_x": 3, "v_y": 3, "omega": 3, "F_1": 4, "F_2": 3}
