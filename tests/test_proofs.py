"""What notebooks 05 (convergence), 06 (equivalence) and 09 (errata and remarks) claim,
pinned at the library level.

Expected values come from the paper's formulas typed in here, from the theory
(the rate -2α, the Euler factor (1 - α dt)²) or from independent numerics
(quadrature of the frozen-input flow), never from the code under test.
"""

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import sympy as sp
from numpy.testing import assert_allclose

import flatnr
from flatnr import T, alpha, bicycle, s, unicycle
from flatnr.symbols import reference_ahead

RNG = np.random.default_rng(20250605)
SAMPLES = 20
L = 2.0


def random_z(model, count=SAMPLES):
    """Random closed-loop states inside Φ's branch (the library's sampler, seeded here)."""
    return model.random_states(count, seed=int(RNG.integers(2**31)))


def at(expression, model, z, rho, a=3.0, horizon=0.5):
    """A sympy expression of z, r(t+T), α, T evaluated at the columns of z (numpy)."""
    arguments = [*model.chain.z, *reference_ahead(model.chain.m), alpha, T]
    return model.numeric.expression(expression, arguments)(*z, *rho, a, horizon)


# --- §III-C: flat = direct + ∂u/∂ỹ ỹ̇ ---------------------------------------------------

@pytest.mark.parametrize("model", [unicycle.model, bicycle.model], ids=["unicycle", "bicycle"])
def test_flat_is_direct_plus_extra_terms(model):
    """The α-terms of "flat" are "direct", the α-free rest is extra_terms, which are zero for
    the unicycle and, for the bicycle, [ω_δ, ȧ] = [-3 (a/v) sin δ cos δ, v³ tan²δ / l²]
    (derived by hand from §IV-B's p̈)."""
    flat, direct = model.controllers["flat"], model.controllers["direct"]
    assert sp.simplify(flat - direct - model.chain.extra_terms).is_zero_matrix
    assert sp.simplify(alpha * flat.diff(alpha) - direct).is_zero_matrix
    if model is unicycle.model:
        by_hand = sp.zeros(2, 1)
    else:
        v, delta, a, wheelbase = bicycle.v, bicycle.delta, bicycle.a, bicycle.l
        by_hand = sp.Matrix([-3 * a / v * sp.sin(delta) * sp.cos(delta),
                             v**3 * sp.tan(delta) ** 2 / wheelbase**2])
    assert sp.simplify(flat.subs(alpha, 0) - by_hand).is_zero_matrix


def test_bicycle_direct_is_nr_with_the_printed_predictor():
    """"direct" = α (∂g/∂u_d)^{-1} e with §IV-B's predictor typed in, u_d = (δ, a)."""
    p_x, p_y, theta, v, delta, a, wb = (bicycle.p_x, bicycle.p_y, bicycle.theta, bicycle.v,
                                        bicycle.delta, bicycle.a, bicycle.l)
    c, s_ = sp.cos(theta), sp.sin(theta)
    g = sp.Matrix([p_x + T * v * c + T**2 / 2 * (a * c - v**2 / wb * s_ * sp.tan(delta)),
                   p_y + T * v * s_ + T**2 / 2 * (a * s_ + v**2 / wb * c * sp.tan(delta))])
    direct = alpha * g.jacobian([delta, a]).inv() * (reference_ahead(2) - g)
    z, rho = random_z(bicycle.model), RNG.uniform(-10, 10, (2, SAMPLES))
    assert_allclose(at(bicycle.model.controllers["direct"], bicycle.model, z, rho),
                    at(direct, bicycle.model, z, rho), rtol=1e-9, atol=1e-9)
    extra = sp.Matrix([-3 * a / v * sp.sin(delta) * sp.cos(delta),
                       v**3 * sp.tan(delta) ** 2 / wb**2])
    assert_allclose(at(bicycle.model.controllers["flat"], bicycle.model, z, rho),
                    at(direct + extra, bicycle.model, z, rho), rtol=1e-9, atol=1e-9)


# --- §III-B: the modified controller ---------------------------------------------------

def _decay_rate(run, low=1e-8, high=1e-2):
    V = 0.5 * np.sum((run.r - run.prediction) ** 2, axis=1)     # constant r: r(t+T) = r(t)
    window = (V > low * V[0]) & (V < high * V[0])
    assert window.sum() > 50
    return np.polyfit(run.t[window], np.log(V[window]), 1)[0]


@pytest.mark.parametrize("name", ["unicycle", "bicycle"])
def test_modified_controller_decays_at_two_alpha(name):
    """V = ½‖r - ŷ(t+T)‖² decays like e^{-2αt} (DOP853, 3 s horizon only: the vehicles
    reach the singular set v = 0 soon after converging to a constant reference)."""
    a, horizon = 2.0, 0.5
    run = flatnr.simulate(name, flatnr.constant([3.0, 2.0]), a, horizon, t_final=3.0,
                          controller="modified", method="accurate", px0=0.0, py0=0.0)
    assert _decay_rate(run) == pytest.approx(-2 * a, rel=1e-6)


def test_modified_unicycle_euler_factor():
    """Euler multiplies e by (1 - α dt) per step: rate 2 ln(1 - α dt)/dt, not -2α."""
    a, dt = 100.0, 1e-3
    run = flatnr.simulate("unicycle", flatnr.constant([3.0, 2.0]), a, 0.02, dt=dt, t_final=0.3,
                          controller="modified", px0=0.0, py0=0.0)
    rate = _decay_rate(run)
    assert rate == pytest.approx(2 * math.log(1 - a * dt) / dt, rel=1e-4)
    assert abs(rate / (-2 * a) - 1) > 0.04


@pytest.mark.parametrize("k", range(5))
def test_modified_chain_spectrum(k):
    """On the trivial chain the library's modified loop (LinearNR, modified=True) has
    characteristic polynomial (s + α) P_0, P_0 the truncated series typed in."""
    A, B, C = (sp.Matrix(M) for M in flatnr.trivial_system(1, k))
    M = flatnr.LinearNR(A, B, C, alpha, T).augmented_matrix(modified=True)
    charpoly = sp.Matrix(M).charpoly(s).as_expr()
    p_0 = sum(math.factorial(k + 1) / sp.factorial(i) * T ** (i - k - 1) * s**i
              for i in range(k + 2))
    assert sp.simplify(charpoly - (s + alpha) * p_0) == 0


# --- §II-A, §III-A: the linear predictor and the trivial chain --------------------------

def test_linear_predictor_is_the_frozen_input_flow_and_printed_is_not():
    """ŷ(t+T) = C e^{AT} x + C ∫_0^T e^{Aτ}dτ B u is the frozen-input flow (solve_ivp);
    the printed C e^{AT} x + C A^{-1} ∫_0^T e^{A(T-τ)}dτ B u is not."""
    A = np.array([[0.0, 1.0], [-1.0, -0.2]])
    B, C = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]])
    horizon, x, u = 0.5, np.array([0.7, -1.3]), np.array([2.0])
    flow = scipy.integrate.solve_ivp(lambda t, z: A @ z + B @ u, (0, horizon), x,
                                     rtol=1e-12, atol=1e-12).y[:, -1]
    nr = flatnr.LinearNR(A, B, C, 10.0, horizon)
    assert_allclose(nr.predict(x, u), C @ flow, rtol=0, atol=1e-9)
    shifted = scipy.integrate.quad_vec(lambda t: scipy.linalg.expm(A * (horizon - t)), 0,
                                       horizon, epsabs=1e-13)[0]
    printed = C @ scipy.linalg.expm(A * horizon) @ x + C @ np.linalg.inv(A) @ shifted @ B @ u
    assert abs(printed - C @ flow).max() > 1e-2


@pytest.mark.parametrize("k", range(4))
def test_trivial_chain_output_is_not_b_transpose(k):
    """B selects the last block, C the first: B = Cᵀ only for k = 0 (§III-A prints B = Cᵀ).

    With the library's C the gain C ∫_0^T e^{Aτ}dτ B is the Appendix's T^{k+1}/(k+1)! I;
    with C := Bᵀ it would be T I."""
    A, B, C = flatnr.trivial_system(2, k)
    assert np.array_equal(B.T, C) == (k == 0)
    integral = flatnr.predictor_matrices(sp.Matrix(A), sp.Matrix(B), T)[1]
    appendix = T ** (k + 1) / math.factorial(k + 1) * sp.eye(2)
    assert sp.simplify(sp.Matrix(C) * integral - appendix) == sp.zeros(2, 2)
    assert sp.simplify(sp.Matrix(B).T * integral - T * sp.eye(2)) == sp.zeros(2, 2)


# --- §IV: the first line of ν̇ and the printed closed forms -----------------------------

@pytest.mark.parametrize("model", [unicycle.model, bicycle.model], ids=["unicycle", "bicycle"])
def test_flat_law_is_nr_on_the_flat_output(model):
    """Under "flat", y^(k+2) along the declared dynamics is α (k+1)!/T^{k+1} (r(t+T) - ŷ):
    the α that the first line of §IV's ν̇ displays omits (Appendix gain typed in)."""
    law = model.controllers["flat"]
    chain = model.chain
    rate = chain.flag[chain.k + 2].xreplace(dict(zip(chain.controls, law, strict=True)))
    nr = alpha * math.factorial(model.chain.k + 1) / T ** (model.chain.k + 1) * (reference_ahead(2)
                                                                      - model.chain.predictor)
    z, rho = random_z(model), RNG.uniform(-10, 10, (2, SAMPLES))
    assert_allclose(at(rate, model, z, rho), at(nr, model, z, rho), rtol=1e-9, atol=1e-9)
    assert np.abs(at(rate - nr / alpha, model, z, rho)).max() > 1e-3     # the α-free line


def test_bicycle_law_at_alpha_one_diverges():
    """The first line of §IV-B's ν̇ alone is the law at α = 1: αT = 0.8 < 1, the chain's
    threshold, and the bicycle diverges on the sine, where α = 30 tracks."""
    summary = flatnr.simulate_batch("bicycle", "sine", alpha=[30.0, 1.0], T=0.8, t_final=30.0,
                                    after=20.0)
    assert summary.diverged.tolist() == [False, True]
    assert summary.max_error[0] < 0.01

def _ccw(angle):
    return sp.Matrix([[sp.cos(angle), -sp.sin(angle)], [sp.sin(angle), sp.cos(angle)]])


def test_unicycle_corrected_formula_is_flat_and_printed_is_not():
    """§IV-A: R counterclockwise with e = r(t+T) - p, typed in; the printed form differs."""
    theta, v = unicycle.theta, unicycle.v
    r, p = reference_ahead(2), sp.Matrix([unicycle.p_x, unicycle.p_y])
    y_hat = p + T * v * sp.Matrix([sp.cos(theta), sp.sin(theta)])
    gain = alpha / T * sp.diag(1, 1 / v)
    corrected = gain * _ccw(theta).T * (r - p) + sp.Matrix([-alpha * v, 0])   # [v̇, ω]
    # R(θ) clockwise, so R^{-1}(θ) is the counterclockwise rotation
    printed = gain * _ccw(theta) * (r - y_hat) + sp.Matrix([-alpha * v, 0])
    z, rho = random_z(unicycle.model), RNG.uniform(-10, 10, (2, SAMPLES))
    flat = at(unicycle.model.controllers["flat"], unicycle.model, z, rho)[::-1]
    assert_allclose(at(corrected, unicycle.model, z, rho), flat, rtol=1e-9, atol=1e-9)
    assert np.all(np.abs(at(printed, unicycle.model, z, rho) - flat).max(axis=0) > 1e-3)
    paper = at(unicycle.paper_controls(), unicycle.model, z, rho)[::-1]
    assert_allclose(paper, at(printed, unicycle.model, z, rho), rtol=1e-9, atol=1e-9)


def test_bicycle_corrected_formula_is_flat_and_printed_is_not():
    """Eq. (dynbicycleNRflat) corrected (typed in) equals "flat"; as printed it does not."""
    p_x, p_y, theta, v, delta, a, wb = (bicycle.p_x, bicycle.p_y, bicycle.theta, bicycle.v,
                                        bicycle.delta, bicycle.a, bicycle.l)
    r, p = reference_ahead(2), sp.Matrix([p_x, p_y])
    c, s_ = sp.cos(theta), sp.sin(theta)
    y_hat = p + T * v * sp.Matrix([c, s_]) + T**2 / 2 * sp.Matrix(
        [a * c - v**2 / wb * s_ * sp.tan(delta), a * s_ + v**2 / wb * c * sp.tan(delta)])
    gain = sp.diag(1, wb * sp.cos(delta) ** 2 / v**2)
    sd = sp.sin(delta) * sp.cos(delta)

    def form(rotation, error, second, first_extra):                 # rows [ȧ, ω_δ]
        bracket = sp.Matrix([T * v + T**2 / 2 * a, second])
        return (2 * alpha / T**2 * (gain * rotation * error - bracket)
                + sp.Matrix([first_extra, -3 * a / v * sd]))

    corrected = form(_ccw(theta).T, r - p, T**2 / 2 * sd, v**3 / wb**2 * sp.tan(delta) ** 2)
    printed = form(_ccw(theta), r - y_hat, sd, v**3 / wb * sp.tan(delta) ** 2)
    z, rho = random_z(bicycle.model), RNG.uniform(-10, 10, (2, SAMPLES))
    flat = at(bicycle.model.controllers["flat"], bicycle.model, z, rho)[::-1]
    assert_allclose(at(corrected, bicycle.model, z, rho), flat, rtol=1e-9, atol=1e-9)
    assert np.all(np.abs(at(printed, bicycle.model, z, rho) - flat).max(axis=0) > 1e-3)
    paper = at(bicycle.paper_controls(), bicycle.model, z, rho)[::-1]
    assert_allclose(paper, at(printed, bicycle.model, z, rho), rtol=1e-9, atol=1e-9)


def test_unicycle_errata_reading_is_flat():
    """§IV-A's formula with R counterclockwise and e = r(t+T) - p(t) is exactly "flat"."""
    reading = unicycle.paper_controls(clockwise=False, error="position")
    assert sp.simplify(reading - unicycle.model.controllers["flat"]) == sp.zeros(2, 1)
    assert unicycle.CORRECTIONS == {"clockwise": False, "error": "position"}


def test_bicycle_errata_reading_misses_flat_by_bracket_and_extra():
    """Eq. (dynbicycleNRflat) with R counterclockwise and e = r(t+T) - p(t), bracket and extra
    as printed, differs from "flat" by the two printed errors only (typed in):
    -2α/T² (1 - T²/2) sin δ cos δ in ω_δ and (1/l - 1/l²) v³ tan²δ in ȧ."""
    delta, v, wb = bicycle.delta, bicycle.v, bicycle.l
    reading = bicycle.paper_controls(clockwise=False, error="position")
    expected = sp.Matrix([-2 * alpha / T**2 * (1 - T**2 / 2) * sp.sin(delta) * sp.cos(delta),
                          (1 / wb - 1 / wb**2) * v**3 * sp.tan(delta) ** 2])   # [ω_δ, ȧ]
    z, rho = random_z(bicycle.model), RNG.uniform(-10, 10, (2, SAMPLES))
    difference = at(reading - bicycle.model.controllers["flat"], bicycle.model, z, rho)
    assert_allclose(difference, at(expected, bicycle.model, z, rho), rtol=1e-9, atol=1e-9)
    assert np.abs(at(expected, bicycle.model, z, rho)).max() > 1e-3


@pytest.fixture(scope="module")
def bicycle_errata_reading():
    """The bicycle whose "paper" controller is eq. (dynbicycleNRflat) with R counterclockwise
    and e = r(t+T) - p(t)."""
    return bicycle.model.with_controller(
        "errata reading", bicycle.paper_controls(clockwise=False, error="position"))


@pytest.mark.parametrize("reference, bound", [("sine", 0.2), ("spiral", 2.0)])
def test_bicycle_errata_reading_converges(bicycle_errata_reading, reference, bound):
    """Under the errata's reading the printed bicycle law converges (Euler, the paper's
    gains and starts), although the literal one diverges; "flat" is ten times closer."""
    model, reading = bicycle.model, bicycle_errata_reading
    runs = {name: flatnr.simulate_batch(law, reference, alpha=flatnr.paper.setting(model).alpha,
                                        T=flatnr.paper.setting(model).T, controller=controller,
                                        t_final=40.0, after=20.0)
            for name, law, controller in (("literal", model, "paper"),
                                          ("reading", reading, "errata reading"),
                                          ("flat", model, "flat"))}
    assert runs["literal"].diverged[0]
    assert not runs["reading"].diverged[0] and runs["reading"].max_error[0] < bound
    assert runs["reading"].max_error[0] > 10 * runs["flat"].max_error[0]


def test_printed_forms_fail_in_closed_loop():
    """The literal bicycle form diverges on the sine; the corrected one ("flat") tracks."""
    setting = flatnr.paper.setting("bicycle")
    with pytest.raises(flatnr.TrajectoryError):
        flatnr.simulate("bicycle", "sine", setting.alpha, setting.T, t_final=20.0,
                        controller="paper")
    run = flatnr.simulate("bicycle", "sine", setting.alpha, setting.T, t_final=40.0)
    assert run.error[run.t >= 20.0].max() < 0.01


# --- §IV-B: the predictor --------------------------------------------------------------

def test_bicycle_predictor_is_second_order_taylor_of_frozen_flow():
    """g(z) differs from the frozen-(δ, a) flow (quadrature) by O(T³): ratio 8 per halving."""
    z = random_z(bicycle.model, 8)
    z[3] = RNG.uniform(0.5, 2.0, 8)                   # moderate speed and steering
    z[4] = RNG.uniform(-0.5, 0.5, 8)

    def flow(state, horizon):
        p_x, p_y, theta, v, delta, a = state

        def rate(t):
            heading = theta + math.tan(delta) / L * (v * t + a * t**2 / 2)
            return (v + a * t) * np.array([math.cos(heading), math.sin(heading)])

        return np.array([p_x, p_y]) + scipy.integrate.quad_vec(rate, 0, horizon, epsabs=1e-14)[0]

    gaps = {}
    for horizon in (0.2, 0.1):
        exact = np.array([flow(z[:, j], horizon) for j in range(z.shape[1])]).T
        gaps[horizon] = np.linalg.norm(exact - bicycle.model.numeric.predictor(z, horizon), axis=0)
    assert np.all(gaps[0.2] > 1e-8)
    assert_allclose(gaps[0.2] / gaps[0.1], 8.0, rtol=0.15)
