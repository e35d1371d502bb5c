"""The flat model machinery (flatnr.flat) on the unicycle and the bicycle (§III, §IV).

Expected values are written out here from the paper's formulas or computed
independently (hand-written numpy maps, finite differences), never taken from
the code under test.
"""

import math

import numpy as np
import pytest
import sympy as sp
from flatnr.model import FlatModel
from numpy.testing import assert_allclose

import flatnr
from flatnr import bicycle, unicycle
from flatnr.errors import ParameterError
from flatnr.symbols import flat_output_derivatives, reference_ahead

L = 2.0
RNG = np.random.default_rng(20240613)
SAMPLES = 25


def random_z(model, count=SAMPLES):
    """Random closed-loop states inside Φ's branch (the library's sampler, seeded here)."""
    return model.random_states(count, seed=int(RNG.integers(2**31)))


def unicycle_psi(z):
    """Ψ of the unicycle by hand (§IV-A): y = p, ẏ = v[cos θ, sin θ]."""
    p_x, p_y, theta, v = z
    return np.array([p_x, p_y, v * np.cos(theta), v * np.sin(theta)])


def bicycle_psi(z):
    """Ψ of the bicycle by hand (§IV-B): y, ẏ = v[cos θ, sin θ], ÿ as printed."""
    p_x, p_y, theta, v, delta, a = z
    return np.array([
        p_x, p_y, v * np.cos(theta), v * np.sin(theta),
        a * np.cos(theta) - v**2 / L * np.sin(theta) * np.tan(delta),
        a * np.sin(theta) + v**2 / L * np.cos(theta) * np.tan(delta)])


PSI_BY_HAND = {"unicycle": unicycle_psi, "bicycle": bicycle_psi}


def predictor_by_hand(model, z, T):
    """ŷ(t+T) = Σ_{i<=k+1} T^i/i! y^(i) from the hand-written Ψ (§IV-A, §IV-B)."""
    w = PSI_BY_HAND[model.name](z)
    return sum(T**i / math.factorial(i) * w[2 * i:2 * i + 2] for i in range(model.chain.k + 2))


def printed_predictor(name):
    """The predictors printed in §IV-A and at the end of §IV-B, typed in (sympy)."""
    T = flatnr.T
    if name == "unicycle":
        c, s = sp.cos(unicycle.theta), sp.sin(unicycle.theta)
        return sp.Matrix([unicycle.p_x + T * unicycle.v * c, unicycle.p_y + T * unicycle.v * s])
    p_x, p_y, theta, v, delta, a, wheelbase = (bicycle.p_x, bicycle.p_y, bicycle.theta,
                                               bicycle.v, bicycle.delta, bicycle.a, bicycle.l)
    c, s, turn = sp.cos(theta), sp.sin(theta), v**2 / wheelbase * sp.tan(delta)
    return sp.Matrix([p_x + T * v * c + T**2 / 2 * (a * c - turn * s),
                      p_y + T * v * s + T**2 / 2 * (a * s + turn * c)])


def extra_terms_by_hand(name):
    """∂u_d/∂ỹ · ỹ̇ (§III-C): zero for the unicycle, the bicycle's closed form below."""
    if name == "unicycle":
        return sp.zeros(2, 1)
    v, a, delta, wheelbase = bicycle.v, bicycle.a, bicycle.delta, bicycle.l
    return sp.Matrix([-3 * a / v * sp.sin(delta) * sp.cos(delta),
                      v**3 * sp.tan(delta) ** 2 / wheelbase**2])


def bicycle_u_d(w):
    """Φ of u_d = [δ, a] by hand (§IV-B): δ = atan(l q / v³), a = ẏ·ÿ / v."""
    _, _, dy_1, dy_2, ddy_1, ddy_2 = w
    speed = np.hypot(dy_1, dy_2)
    q = ddy_2 * dy_1 - ddy_1 * dy_2
    return np.array([np.arctan(L * q / speed**3), (dy_1 * ddy_1 + dy_2 * ddy_2) / speed])


def numeric(expression, model, z, rho=(0.0, 0.0), alpha=3.0, T=0.5):
    """Evaluate a sympy expression of the closed-loop symbols at the columns of z."""
    arguments = [*model.chain.z, *reference_ahead(model.chain.m), flatnr.alpha, flatnr.T]
    rho = np.broadcast_to(np.reshape(rho, (model.chain.m, -1)), (model.chain.m, z.shape[1]))
    return model.numeric.expression(expression, arguments)(*z, *rho, alpha, T)


@pytest.mark.parametrize("model, z, x_d, u_d, controls, inputs, k", [
    (unicycle.model, "p_x p_y theta v", "p_x p_y", "theta v", "thetadot vdot", "v omega", 0),
    (bicycle.model, "p_x p_y theta v delta a", "p_x p_y theta v", "delta a", "deltadot adot",
     "a omega_delta", 1),
])
def test_chain_extension_and_partition(model, z, x_d, u_d, controls, inputs, k):
    """§IV: k, z = states + extended inputs, x_d / u_d as the paper partitions them."""
    names = lambda symbols: " ".join(s.name for s in symbols)  # noqa: E731
    assert (model.chain.k, model.chain.r) == (k, k + 2)
    assert names(model.chain.z) == z
    assert names(model.chain.x_d) == x_d
    assert names(model.chain.u_d) == u_d
    assert names(model.chain.controls) == controls
    assert names(model.inputs) == inputs


@pytest.mark.parametrize("model", [unicycle.model, bicycle.model], ids=["unicycle", "bicycle"])
def test_symbolic_round_trip_and_flatness(model):
    """Ψ∘Φ = id and d/dt Φ(x) = f(Φ(x), Φ(u)) simplify to zero (§II-B).

    Both residuals are also formed here from the declaration (Φ, f) and the derived Ψ,
    so a residual method that returned zeros would not pass.
    """
    assert model.chain.round_trip_residual().is_zero_matrix
    assert model.chain.parametrisation_residual().is_zero_matrix
    phi = {c: model.parametrisation[c] for c in model.chain.z}
    assert sp.simplify(model.chain.psi.xreplace(phi) - model.chain.w).is_zero_matrix
    chain = flat_output_derivatives(model.chain.m, model.chain.k + 2)
    moves = [(chain[j][i], chain[j + 1][i]) for j in range(model.chain.k + 2)
             for i in range(model.chain.m)]
    for state, rate in zip(model.states, model.dynamics, strict=True):
        along_chain = sum(sp.diff(model.parametrisation[state], y) * dy for y, dy in moves)
        substituted = rate.xreplace({c: model.parametrisation[c]
                                     for c in model.states + model.inputs})
        assert sp.simplify(along_chain - substituted) == 0, state


@pytest.mark.parametrize("model", [unicycle.model, bicycle.model], ids=["unicycle", "bicycle"])
def test_numeric_round_trips(model):
    """Φ∘Ψ = id on random z and Ψ∘Φ = id on random w."""
    z = random_z(model)
    assert_allclose(model.numeric.phi(model.numeric.psi(z)), z, rtol=1e-12, atol=1e-12)
    w = RNG.uniform(-4, 4, (len(model.chain.w), SAMPLES))
    assert_allclose(model.numeric.psi(model.numeric.phi(w)), w, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("model", [unicycle.model, bicycle.model], ids=["unicycle", "bicycle"])
def test_psi_matches_the_printed_derivatives(model):
    """Ψ from Lie derivatives equals §IV's ṗ = v[cos θ, sin θ] and (bicycle)
    p̈ = [a cos θ - v²/l sin θ tan δ, …]."""
    z = random_z(model)
    assert_allclose(model.numeric.psi(z), PSI_BY_HAND[model.name](z), rtol=1e-12)


@pytest.mark.parametrize("model", [unicycle.model, bicycle.model], ids=["unicycle", "bicycle"])
def test_flatsys_round_trip(model):
    """python-control FlatSystem: reverse(forward(z, u̇_d)) = (z, u̇_d), and back."""
    system = model.flatsys()
    z = random_z(model, 1)[:, 0]
    controls = RNG.uniform(-2, 2, model.chain.m)
    flag = system.forward(z, controls)
    assert [len(f) for f in flag] == [model.chain.k + 3] * model.chain.m
    z_back, controls_back = system.reverse(flag)
    assert_allclose(z_back, z, rtol=1e-12, atol=1e-12)
    assert_allclose(controls_back, controls, rtol=1e-10, atol=1e-10)
    flag_back = system.forward(z_back, controls_back)
    assert_allclose(np.array(flag_back), np.array(flag), rtol=1e-10, atol=1e-10)


def test_unicycle_flatsys_forward_is_the_chain():
    """forward gives [y, ẏ, ÿ] with ẏ = v[cos θ, sin θ], ÿ = v̇[cos, sin] + vω[-sin, cos]."""
    theta, v, omega, v_dot = 0.7, 1.5, -0.4, 0.9
    flag = unicycle.model.flatsys().forward([1.0, 2.0, theta, v], [omega, v_dot])
    expected = [[1.0, v * math.cos(theta), v_dot * math.cos(theta) - v * omega * math.sin(theta)],
                [2.0, v * math.sin(theta), v_dot * math.sin(theta) + v * omega * math.cos(theta)]]
    assert_allclose(np.array(flag), expected, rtol=1e-14)


@pytest.mark.parametrize("model", [unicycle.model, bicycle.model], ids=["unicycle", "bicycle"])
def test_predictor_equals_the_printed_predictors(model):
    """g(z) = Σ T^i/i! y^(i)(z) is the paper's ŷ(t+T), typed in here (sympy identity);
    the library's transcription (paper_predictor) is the same, and so is the numeric g."""
    printed = printed_predictor(model.name)
    assert sp.simplify(model.chain.predictor - printed).is_zero_matrix
    module = unicycle if model is unicycle.model else bicycle
    assert sp.simplify(module.paper_predictor() - printed).is_zero_matrix
    z = random_z(model)
    assert_allclose(model.numeric.predictor(z, 0.7), predictor_by_hand(model, z, 0.7),
                    rtol=1e-12, atol=1e-12)


def test_singular_sets():
    """det(∂g/∂u_d) vanishes at v = 0 (both) and has a pole at cos δ = 0 (bicycle)."""
    assert set(unicycle.model.chain.singular_factors) == {unicycle.v}
    assert set(bicycle.model.chain.singular_factors) == {bicycle.v, sp.cos(bicycle.delta)}
    determinant = sp.simplify(bicycle.model.chain.dg_du.det())
    expected = -flatnr.T**4 * bicycle.v**2 / (4 * bicycle.l * sp.cos(bicycle.delta) ** 2)
    assert sp.simplify(determinant - expected) == 0


def test_unicycle_flat_equals_direct():
    """§IV-A: ∂u/∂ỹ = 0, so the flat controller is Wardi's NR on (x_d, u_d)."""
    model = unicycle.model
    assert model.chain.extra_terms.is_zero_matrix
    assert sp.simplify(model.controllers["flat"] - model.controllers["direct"]).is_zero_matrix


def test_bicycle_flat_minus_direct_is_the_chain_rule_term():
    """§III-C: flat - direct = ∂u_d/∂ỹ · ỹ̇, the latter by finite differences along the chain.

    From w = Ψ(z), move along the trivial chain with ν frozen, ỹ(s) = (y + sẏ + s²ν/2,
    ẏ + sν), and difference the hand-written Φ of u_d.
    """
    model = bicycle.model
    z = random_z(model)
    rho = RNG.uniform(-10, 10, (2, SAMPLES))
    difference = (numeric(model.controllers["flat"], model, z, rho)
                  - numeric(model.controllers["direct"], model, z, rho))
    w = bicycle_psi(z)
    velocity, nu = w[2:4], w[4:6]
    step = 1e-5

    def shifted(s):
        return np.concatenate([w[0:2] + s * velocity + s**2 / 2 * nu, velocity + s * nu, nu])

    chain_term = (bicycle_u_d(shifted(step)) - bicycle_u_d(shifted(-step))) / (2 * step)
    assert_allclose(difference, chain_term, rtol=1e-6, atol=1e-8)
    assert_allclose(model.numeric.extra_terms(z), chain_term, rtol=1e-6, atol=1e-8)


def test_bicycle_chain_rule_term_closed_form():
    """∂u_d/∂ỹ · ỹ̇ = [-3 (a/v) sin δ cos δ, v³ tan²δ / l²] (rows [ω_δ, ȧ])."""
    expected = extra_terms_by_hand("bicycle")
    assert sp.simplify(bicycle.model.chain.extra_terms - expected).is_zero_matrix


@pytest.mark.parametrize("model", [unicycle.model, bicycle.model], ids=["unicycle", "bicycle"])
def test_direct_plus_extra_is_flat(model):
    """§III-C: "direct+extra" = α (∂g/∂u_d)^{-1} e + ∂u_d/∂ỹ·ỹ̇ equals "flat" symbolically.

    The expected form is built here from the printed predictor and the hand-derived
    extra terms, not from the model's predictor, Jacobian or extra_terms.
    """
    controller = model.controllers["direct+extra"]
    printed = printed_predictor(model.name)
    error = reference_ahead(model.chain.m) - printed
    by_hand = (flatnr.alpha * printed.jacobian(model.chain.u_d).inv() * error
               + extra_terms_by_hand(model.name))
    z, rho = random_z(model), RNG.uniform(-10, 10, (2, SAMPLES))
    assert_allclose(numeric(controller, model, z, rho), numeric(by_hand, model, z, rho),
                    rtol=1e-9, atol=1e-9)
    assert sp.simplify(controller - model.controllers["flat"]).is_zero_matrix
    assert_allclose(model.numeric.controls("direct+extra", z, rho, 3.0, 0.5),
                    model.numeric.controls("flat", z, rho, 3.0, 0.5), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("model", [unicycle.model, bicycle.model], ids=["unicycle", "bicycle"])
def test_controllers_act_as_designed(model):
    """flat/modified drive the chain as §III says; direct solves ∂g/∂u_d u̇_d = α e."""
    z = random_z(model)
    rho = RNG.uniform(-10, 10, (2, SAMPLES))
    alpha, T = 3.0, 0.5
    system = model.flatsys()
    error = rho - predictor_by_hand(model, z, T)
    gain = math.factorial(model.chain.k + 1) / T ** (model.chain.k + 1)
    w = PSI_BY_HAND[model.name](z)
    drift = sum(T**i / math.factorial(i) * w[2 * (i + 1):2 * (i + 2)]
                for i in range(model.chain.k + 1))
    expected = {"flat": alpha * gain * error, "modified": gain * (alpha * error - drift)}
    for name, nu_dot in expected.items():
        controls = model.numeric.controls(name, z, rho, alpha, T)
        top = np.array([system.forward(z[:, j], controls[:, j]) for j in range(SAMPLES)])
        assert_allclose(top[:, :, -1].T, nu_dot, rtol=1e-9, atol=1e-9)
    # direct: ∂g/∂u_d u̇_d = α e, the Jacobian by central differences of the hand predictor
    controls = model.numeric.controls("direct", z, rho, alpha, T)
    step = 1e-6
    columns = []
    for name in (c.name for c in model.chain.u_d):
        shift = np.zeros_like(z)
        shift[[c.name for c in model.chain.z].index(name)] = step
        columns.append((predictor_by_hand(model, z + shift, T)
                        - predictor_by_hand(model, z - shift, T)) / (2 * step))
    jacobian = np.stack(columns, axis=1)                       # (output, u_d, sample)
    assert_allclose(np.einsum("ijs,js->is", jacobian, controls), alpha * error, rtol=1e-6,
                    atol=1e-6)


@pytest.mark.parametrize("model", [unicycle.model, bicycle.model], ids=["unicycle", "bicycle"])
def test_flat_controller_equals_phi_chain_rule(model):
    """The simplified z-form of "flat" equals u̇_d through Φ at w = Ψ(z) (flatsys reverse)."""
    z = random_z(model)
    rho = RNG.uniform(-10, 10, (2, SAMPLES))
    alpha, T = 3.0, 0.5
    nu_dot = alpha * math.factorial(model.chain.k + 1) / T ** (model.chain.k + 1) * (
        rho - predictor_by_hand(model, z, T))
    w = PSI_BY_HAND[model.name](z)
    system = model.flatsys()
    for j in range(SAMPLES):
        flag = np.vstack([w[:, j].reshape(-1, model.chain.m), nu_dot[:, j]]).T
        _, controls = system.reverse(flag)
        assert_allclose(controls, model.numeric.controls("flat", z[:, [j]], rho[:, [j]],
                                                          alpha, T)[:, 0], rtol=1e-9)


def test_unicycle_paper_formula():
    """§IV-A's [v̇; ω] equals "flat" only with R counterclockwise and e = r(t+T) - p(t).

    With e = r - ŷ (eq. controller) the -αv term counts the prediction twice:
    the difference is exactly [ω, v̇] = [0, -αv].
    """
    flat = unicycle.model.controllers["flat"]
    corrected = unicycle.paper_controls(**unicycle.CORRECTIONS)
    assert sp.simplify(corrected - flat).is_zero_matrix
    double_count = unicycle.paper_controls(clockwise=False) - flat
    assert sp.simplify(double_count - sp.Matrix([0, -flatnr.alpha * unicycle.v])).is_zero_matrix
    literal = numeric(unicycle.paper_controls() - flat, unicycle.model, random_z(unicycle.model),
                      RNG.uniform(-10, 10, (2, SAMPLES)))
    assert np.all(np.abs(literal).max(axis=0) > 1e-3)


def test_bicycle_paper_formula():
    """Eq. (dynbicycleNRflat) equals "flat" after all four corrections, and each is needed.

    R counterclockwise; e = r(t+T) - p(t); bracket [Tv + T²a/2, (T²/2) sin δ cos δ];
    ȧ extra term v³ tan²δ / l² (printed: / l).
    """
    flat = bicycle.model.controllers["flat"]
    assert sp.simplify(bicycle.paper_controls(**bicycle.CORRECTIONS) - flat).is_zero_matrix
    z, rho = random_z(bicycle.model), RNG.uniform(-10, 10, (2, SAMPLES))
    for key in bicycle.CORRECTIONS:
        partial = {name: value for name, value in bicycle.CORRECTIONS.items() if name != key}
        difference = numeric(bicycle.paper_controls(**partial) - flat, bicycle.model, z, rho)
        assert np.abs(difference).max() > 1e-3, key
    literal = numeric(bicycle.paper_controls() - flat, bicycle.model, z, rho)
    assert np.all(np.abs(literal).max(axis=0) > 1e-3)


def test_bicycle_without_bracket_is_the_other_fix():
    """With e = r - ŷ as the paper defines it, the bracket must be dropped instead."""
    flat = bicycle.model.controllers["flat"]
    other = bicycle.paper_controls(clockwise=False, bracket=sp.zeros(2, 1),
                                   extra=bicycle.CORRECTIONS["extra"])
    assert sp.simplify(other - flat).is_zero_matrix


def test_third_model_needs_no_new_controller_code():
    """A planar point mass (k = 0): every controller is the linear NR of flatnr.linear."""
    p_x, p_y, v_x, v_y, a_x, a_y = sp.symbols("p_x p_y v_x v_y a_x a_y", real=True)
    (y_1, y_2), (dy_1, dy_2), (ddy_1, ddy_2) = flat_output_derivatives(2, 2)
    model = FlatModel(
        "point mass", states=(p_x, p_y, v_x, v_y), inputs=(a_x, a_y),
        dynamics=(v_x, v_y, a_x, a_y), flat_output=(p_x, p_y),
        parametrisation={p_x: y_1, p_y: y_2, v_x: dy_1, v_y: dy_2, a_x: ddy_1, a_y: ddy_2})
    assert [c.name for c in model.chain.u_d] == ["v_x", "v_y"]
    A, B, C = flatnr.trivial_system(2, 0)
    linear = flatnr.LinearNR(A, B, C, 4.0, 0.3)
    z = RNG.uniform(-3, 3, 4)
    rho = RNG.uniform(-3, 3, 2)
    expected = linear.u_dot(z[:2], z[2:], rho)
    for name in ("flat", "direct"):
        assert_allclose(model.numeric.controls(name, z, rho, 4.0, 0.3), expected, rtol=1e-12)
    result = flatnr.simulate(model, flatnr.constant([1.0, -2.0]), 4.0, 0.3, t_final=8.0,
                             px0=0.0, py0=0.0, vx0=0.0, vy0=0.0)
    assert result.error[-1] < 1e-6
    with pytest.raises(ParameterError, match="^controller: the paper prints no") as caught:
        model.controllers["paper"]
    assert caught.value.parameter == "controller"


def test_inconsistent_declaration_raises():
    """ẏ that needs a recovered input (here ω in ṗ_x): Φ no longer parametrises the
    dynamics, and the declaration is refused when it is made."""
    p_x, p_y, theta = unicycle.p_x, unicycle.p_y, unicycle.theta
    v, omega = unicycle.v, unicycle.omega
    with pytest.raises(ParameterError, match="inconsistent") as caught:
        FlatModel("broken", states=(p_x, p_y, theta), inputs=(v, omega),
                  dynamics=(v * sp.cos(theta) + omega, v * sp.sin(theta), omega),
                  flat_output=(p_x, p_y), parametrisation=unicycle.model.parametrisation)
    assert caught.value.parameter == "parametrisation"


def test_with_parameters():
    """A wheelbase l = 3 reaches the numeric maps; unknown parameters are refused."""
    longer = bicycle.model.with_parameters(l=3.0)
    p_x, p_y, theta, v, delta, a = 0.0, 0.0, 0.4, 2.0, 0.3, 0.5
    w = longer.numeric.psi(np.array([p_x, p_y, theta, v, delta, a]))
    expected = a * math.cos(theta) - v**2 / 3.0 * math.sin(theta) * math.tan(delta)
    assert w[4] == pytest.approx(expected, rel=1e-14)
    with pytest.raises(ParameterError) as caught:
        bicycle.model.with_parameters(wheelbase=3.0)
    assert caught.value.parameter == "wheelbase"
    assert "['l']" in str(caught.value)                        # says what to pass instead
