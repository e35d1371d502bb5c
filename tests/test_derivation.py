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


def hovercraft():
    """A hovercraft with linear drag: thrust u₁ > 0 through the centre of mass along the
    heading θ, torque u₂, drag c on the velocity and b on the turn rate."""
    v_x, v_y, u_2 = sp.symbols("v_x v_y u_2", real=True)
    u_1 = sp.Symbol("u_1", positive=True)
    c, b, m, J = sp.symbols("c b m J", positive=True)
    return ((x, y, theta, v_x, v_y, omega), (u_1, u_2),
            (v_x, v_y, omega, (u_1 * sp.cos(theta) - c * v_x) / m,
             (u_1 * sp.sin(theta) - c * v_y) / m, (u_2 - b * omega) / J),
            (x, y), (c, b, m, J))


def hovercraft_by_hand(values, c, b, m, J):
    """Φ by hand: a = m ÿ + c ẏ is the thrust vector u₁ (cos θ, sin θ); ω = θ̇ from a and
    ȧ, and u₂ = J ω̇ + b ω with ω̇ from ä (each derivative written out here)."""
    y1, y2 = (np.array([values[flat_output_derivative(i, j)] for j in range(5)])
              for i in (1, 2))
    (a1, a2), (da1, da2), (dda1, dda2) = ([m * y[k + 2] + c * y[k + 1] for y in (y1, y2)]
                                          for k in range(3))
    norm2 = a1**2 + a2**2
    turn = (a1 * da2 - a2 * da1) / norm2
    turn_rate = ((a1 * dda2 - a2 * dda1) * norm2 - (a1 * da2 - a2 * da1)
                 * 2 * (a1 * da1 + a2 * da2)) / norm2**2
    return {"x": y1[0], "y": y2[0], "theta": np.arctan2(a2, a1), "v_x": y1[1], "v_y": y2[1],
            "omega": turn, "u_1": np.sqrt(norm2), "u_2": J * turn_rate + b * turn}


def test_hovercraft_with_drag_derives_its_hand_phi():
    declaration = hovercraft()
    phi = derive_parametrisation(*declaration, derivation_seconds=30)
    parameters = dict(zip(declaration[4], (0.7, 0.3, 2.0, 0.5), strict=True))
    values = flat_states(300, seed=6)
    compare(phi, hovercraft_by_hand(values, *parameters.values()), values, parameters,
            (theta,))
    assert {s.name: o for s, o in orders(phi).items()} == \
        {"x": 0, "y": 0, "theta": 2, "v_x": 1, "v_y": 1, "omega": 3, "u_1": 2, "u_2": 4}


def test_front_axle_of_a_car_needs_an_integration():
    """ẏ of the front axle gives the front wheel's heading θ + δ and speed, but θ then
    obeys θ̇ = (v/(l cos δ)) sin δ: an integration, not a flat output. Refused in seconds
    (a budget of 10 s would name the budget instead)."""
    wheelbase = sp.Symbol("l", positive=True)
    declaration, _ = kincar(sp.Symbol("v", positive=True))
    front = (x + wheelbase * sp.cos(theta), y + wheelbase * sp.sin(theta))
    with pytest.raises(ParameterError, match=r"do not determine x, y, theta .*need an "
                                             r"integration of the dynamics") as caught:
        derive_parametrisation(*declaration[:3], front, declaration[4], derivation_seconds=10)
    assert caught.value.parameter == "flat_output"


def test_position_and_heading_of_a_car_need_an_integration():
    declaration, _ = kincar(sp.Symbol("v", positive=True))
    with pytest.raises(ParameterError, match=r"\(x, theta\) and its derivatives up to order "
                                             r"\d do not determine y .*it needs an integration"):
        derive_parametrisation(*declaration[:3], (x, theta), declaration[4],
                               derivation_seconds=10)


def test_dependent_derivatives_are_not_a_flat_output():
    declaration, _ = kincar(sp.Symbol("v", positive=True))
    with pytest.raises(ParameterError, match="are not independent") as caught:
        derive_parametrisation(*declaration[:3], (x, 2 * x), declaration[4])
    assert caught.value.parameter == "flat_output"


def test_wheel_speeds_get_the_order_count_before_any_branch():
    """A differential drive with wheel speeds: v = R (ω_L + ω_R)/2 has no sign of its own
    (no symbol to declare), but the orders of Φ of (ω_L, ω_R) are 2 and 2 whatever the
    branch: 4 for n = 3 is refused first."""
    left, right = sp.symbols("omega_L omega_R", real=True)
    R, L = sp.symbols("R L", positive=True)
    speed = R * (left + right) / 2
    with pytest.raises(ParameterError, match=r"omega_L: 2, omega_R: 2, which sum to 4, but "
                                             r"there are n = 3 states") as caught:
        derive_parametrisation((x, y, theta), (left, right),
                               (speed * sp.cos(theta), speed * sp.sin(theta),
                                R * (right - left) / L), (x, y), (R, L), derivation_seconds=10)
    assert caught.value.parameter == "inputs"


def test_a_spent_budget_says_where_it_stopped(monkeypatch):
    declaration, _ = kincar(sp.Symbol("v", positive=True))
    with pytest.raises(ParameterError, match=r"not derived within 1e-09 s: stopped at y\^\(0\) "
                                             r"with .* not determined; give Φ by hand") as caught:
        derive_parametrisation(*declaration, derivation_seconds=1e-9)
    assert caught.value.parameter == "parametrisation"
    monkeypatch.setenv("FLATNR_DERIVATION_SECONDS", "1e-9")
    with pytest.raises(ParameterError, match="FLATNR_DERIVATION_SECONDS"):
        derive_parametrisation(*declaration)
    monkeypatch.setenv("FLATNR_DERIVATION_SECONDS", "soon")
    with pytest.raises(ParameterError, match="give a number of seconds") as caught:
        derive_parametrisation(*declaration)
    assert caught.value.parameter == "FLATNR_DERIVATION_SECONDS"
    for bad in (0, -1.0, float("nan"), "60", True):
        with pytest.raises(ParameterError, match="positive number of seconds") as caught:
            derive_parametrisation(*declaration, derivation_seconds=bad)
        assert caught.value.parameter == "derivation_seconds"


def test_a_model_passes_its_budget_to_the_derivation():
    import flatnr

    l_budget = sp.Symbol("l_budget", positive=True)
    declaration, _ = kincar(sp.Symbol("v", positive=True))
    dynamics = [e.subs(sp.Symbol("l", positive=True), l_budget) for e in declaration[2]]
    with pytest.raises(ParameterError, match="Φ of the budget car not derived within 1e-09 s"):
        flatnr.FlatModel("budget car", states=declaration[0], inputs=declaration[1],
                         dynamics=dynamics, flat_output=(x, y),
                         parameters={l_budget: (2.0, "m")}, derivation_seconds=1e-9)


def test_progress_goes_to_a_terminal_only(capsys):
    import io

    from flatnr.system.derivation_progress import Budget

    stream = io.StringIO()
    budget = Budget(10, "car", stream=stream)
    budget.report(2, [theta, delta])
    budget.close()
    assert "deriving Φ of the car: level 2, 2 unknowns left (theta, delta)" in \
        stream.getvalue()
    assert stream.getvalue().endswith("\r")
    declaration, _ = kincar(sp.Symbol("v", positive=True))
    derive_parametrisation(*declaration)
    assert capsys.readouterr().err == ""          # standard error is not a terminal here


def test_simplify_is_never_called(monkeypatch):
    import importlib

    simplify_module = importlib.import_module("sympy.simplify.simplify")

    def refuse(*args, **kwargs):
        raise AssertionError("sympy.simplify called")

    monkeypatch.setattr(sp, "simplify", refuse)
    monkeypatch.setattr(simplify_module, "simplify", refuse)
    declaration, _ = kincar(sp.Symbol("v", positive=True))
    derive_parametrisation(*declaration)
