"""Tests of flatnr.linear: the NR controller on LTI plants and its α-stability analysis.

Expected values come from independent computations (scipy integration, explicit
matrix exponentials, numpy eigenvalues and roots, the paper's closed forms built by
hand in sympy), never from the code under test.
"""

import math

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import sympy as sp
from numpy.testing import assert_allclose

from flatnr import (
    LinearNR,
    T,
    alpha,
    alpha_threshold,
    augmented_matrix,
    characteristic_polynomial,
    p_alpha,
    p_terms,
    predictor_matrices,
    q_polynomial,
    s,
    stabilised_chain,
    sufficient_condition,
    trivial_system,
)

ORDERS = [(m, k) for m in (1, 2, 3) for k in range(5)]

# ---------------------------------------------------------------------------
# independent references


def chain_by_hand(m, k):
    """The trivial chain of eq. (trivial_system_dynamics), block by block."""
    n = m * (k + 1)
    A = np.zeros((n, n))
    for i in range(k):
        A[i * m:(i + 1) * m, (i + 1) * m:(i + 2) * m] = np.eye(m)
    B = np.zeros((n, m))
    B[k * m:, :] = np.eye(m)
    C = np.zeros((m, n))
    C[:, :m] = np.eye(m)
    return A, B, C


def chain_exponential(m, k, tau):
    """The Appendix's e^{Aτ}: block (i, j) is τ^(j-i)/(j-i)! I for j >= i."""
    n = m * (k + 1)
    E = np.zeros((n, n))
    for i in range(k + 1):
        for j in range(i, k + 1):
            block = tau ** (j - i) / math.factorial(j - i) * np.eye(m)
            E[i * m:(i + 1) * m, j * m:(j + 1) * m] = block
    return E


def integral_by_quadrature(A, B, horizon):
    """∫_0^T e^{Aτ} dτ B by adaptive quadrature of scipy's expm."""
    value, _ = scipy.integrate.quad_vec(lambda tau: scipy.linalg.expm(A * tau) @ B, 0, horizon,
                                        epsabs=1e-13, epsrel=1e-12)
    return value


def predict_by_integration(A, B, C, x, u, horizon):
    """ŷ(t+T) = C ζ(t+T), ζ' = A ζ + B u with u frozen and ζ(t) = x."""
    solution = scipy.integrate.solve_ivp(lambda _, z: A @ z + B @ u, (0, horizon), x,
                                         method="DOP853", rtol=1e-12, atol=1e-13)
    return C @ solution.y[:, -1]


def random_plant(seed, n, m):
    """A random plant with nonsingular A and a well-conditioned C ∫e^{Aτ}dτ B."""
    rng = np.random.default_rng(seed)
    while True:
        A = rng.standard_normal((n, n))
        B = rng.standard_normal((n, m))
        C = rng.standard_normal((m, n))
        gain = C @ integral_by_quadrature(A, B, 1.0)
        if np.linalg.cond(A) < 1e3 and np.linalg.cond(gain) < 1e3:
            return A, B, C


def assert_same_spectrum(a, b, rtol=1e-7, atol=1e-8):
    """Eigenvalue multisets agree (greedy nearest matching, robust to ordering)."""
    a, b = list(np.asarray(a, dtype=complex)), list(np.asarray(b, dtype=complex))
    assert len(a) == len(b)
    for value in a:
        distances = [abs(value - other) for other in b]
        j = int(np.argmin(distances))
        assert distances[j] <= atol + rtol * abs(value), (value, b)
        b.pop(j)


def chain_polynomial_roots(k, a, horizon):
    """Roots of s^{k+2} + α (k+1)!/T^{k+1} Σ_{i<=k+1} T^i s^i / i!, built from scratch."""
    c = a * math.factorial(k + 1) / horizon ** (k + 1)
    coeffs = [1.0] + [c * horizon**i / math.factorial(i) for i in range(k + 1, -1, -1)]
    return np.roots(coeffs)


# ---------------------------------------------------------------------------
# trivial_system, stabilised_chain


@pytest.mark.parametrize("m, k", ORDERS)
def test_trivial_system_matrices(m, k):
    A, B, C = trivial_system(m, k)
    n = m * (k + 1)
    assert A.shape == (n, n) and B.shape == (n, m) and C.shape == (m, n)
    A0, B0, C0 = chain_by_hand(m, k)
    assert_allclose(A, A0, atol=0)
    # B selects the last block (the input ν = y^(k+1) drives y^(k)), C the first (y)
    assert_allclose(B, np.vstack([np.zeros((m * k, m)), np.eye(m)]), atol=0)
    assert_allclose(C, np.hstack([np.eye(m), np.zeros((m, m * k))]), atol=0)


@pytest.mark.parametrize("m, k", ORDERS)
def test_trivial_system_nilpotent_of_index_k_plus_1(m, k):
    A, _, _ = trivial_system(m, k)
    assert not np.any(np.linalg.matrix_power(A, k + 1))
    assert np.any(np.linalg.matrix_power(A, k))
    assert np.linalg.matrix_rank(A) == m * k


@pytest.mark.parametrize("m, k", ORDERS)
def test_b_equals_c_transpose_only_for_k_zero(m, k):
    # the paper prints B = C^T; that only holds for k = 0
    _, B, C = trivial_system(m, k)
    assert np.array_equal(B, C.T) == (k == 0)


@pytest.mark.parametrize("m, k", [(1, 1), (1, 3), (2, 2), (3, 1)])
def test_chain_transfer_function_is_pure_integrator(m, k):
    # with B = last block, C = first block: C (sI - A)^{-1} B = s^{-(k+1)} I (Appendix);
    # B = C^T (first block) instead would give 1/s I: a single integrator
    A, B, C = trivial_system(m, k)
    n = A.shape[0]
    for point in (0.7, 2.0 + 1.5j, -3.0j + 0.2):
        resolvent = np.linalg.inv(point * np.eye(n) - A)
        assert_allclose(C @ resolvent @ B, point ** -(k + 1) * np.eye(m), rtol=1e-12)
        assert_allclose(C @ resolvent @ C.T, point ** -1 * np.eye(m), rtol=1e-12)


@pytest.mark.parametrize("m", [0, -1, 1.5, 2.0, "2", None, np.float64(1.0)])
def test_trivial_system_bad_m(m):
    with pytest.raises(ValueError, match=r"\bm\b"):
        trivial_system(m, 1)


@pytest.mark.parametrize("k", [-1, -5, 0.5, 1.0, "1", None])
def test_trivial_system_bad_k(k):
    with pytest.raises(ValueError, match=r"\bk\b"):
        trivial_system(1, k)


def test_trivial_system_numpy_integers_accepted():
    for got, expected in zip(trivial_system(np.int64(2), np.int32(1)), chain_by_hand(2, 1),
                             strict=True):
        assert_allclose(got, expected, atol=0)


@pytest.mark.parametrize("m, gains", [(1, [1, 5, 10, 10, 5]), (2, [6, 11, 6]), (1, [3]),
                                      (3, [2, 3])])
def test_stabilised_chain(m, gains):
    A, B, C = stabilised_chain(m, gains)
    order = len(gains)
    A0, B0, C0 = chain_by_hand(m, order - 1)
    for i, gain in enumerate(gains):
        A0[(order - 1) * m:, i * m:(i + 1) * m] = -gain * np.eye(m)
    assert_allclose(A, A0, atol=0)
    assert_allclose(B, B0, atol=0)
    assert_allclose(C, C0, atol=0)
    # det(sI - A) = (s^{k+1} + K_{k+1} s^k + ... + K_1)^m
    scalar = [1] + list(gains[::-1])
    expected = np.array([1.0])
    for _ in range(m):
        expected = np.polymul(expected, scalar)
    assert_allclose(np.poly(A), expected, rtol=1e-6, atol=1e-6)


def test_stabilised_chain_zero_gains_is_the_chain():
    # against the chain built by hand (trivial_system itself calls stabilised_chain)
    for got, expected in zip(stabilised_chain(2, [0, 0, 0]), chain_by_hand(2, 2), strict=True):
        assert_allclose(got, expected, atol=0)


def test_stabilised_chain_bad_input():
    with pytest.raises(ValueError, match="gains"):
        stabilised_chain(1, [])
    with pytest.raises(ValueError, match=r"\bm\b"):
        stabilised_chain(0, [1, 2])


# ---------------------------------------------------------------------------
# predictor_matrices, LinearNR.predict


@pytest.mark.parametrize("m, k", [(1, 0), (1, 3), (2, 2), (3, 1)])
@pytest.mark.parametrize("horizon", [0.3, 1.0, 2.5])
def test_predictor_matrices_chain(m, k, horizon):
    A, B, _ = trivial_system(m, k)
    exponential, integral = predictor_matrices(A, B, horizon)
    assert_allclose(exponential, chain_exponential(m, k, horizon), rtol=1e-12, atol=1e-14)
    assert_allclose(integral, integral_by_quadrature(A.astype(float), B, horizon),
                    rtol=1e-10, atol=1e-13)
    # Appendix: C ∫_0^T e^{Aτ} dτ B = T^{k+1}/(k+1)! I
    C = chain_by_hand(m, k)[2]
    assert_allclose(C @ integral, horizon ** (k + 1) / math.factorial(k + 1) * np.eye(m),
                    rtol=1e-12)


@pytest.mark.parametrize("seed, n, m", [(0, 3, 1), (1, 4, 2), (2, 5, 3)])
@pytest.mark.parametrize("horizon", [0.4, 1.3])
def test_predictor_matrices_nonsingular(seed, n, m, horizon):
    A, B, _ = random_plant(seed, n, m)
    exponential, integral = predictor_matrices(A, B, horizon)
    # e^{AT} through the eigendecomposition (independent of any expm)
    eigenvalues, V = np.linalg.eig(A)
    assert_allclose(exponential, (V * np.exp(eigenvalues * horizon)) @ np.linalg.inv(V),
                    rtol=1e-9, atol=1e-11)
    assert_allclose(integral, integral_by_quadrature(A, B, horizon), rtol=1e-9, atol=1e-12)
    # invertible A: ∫_0^T e^{Aτ} dτ = A^{-1} (e^{AT} - I)
    closed = np.linalg.solve(A, scipy.linalg.expm(A * horizon) - np.eye(n)) @ B
    assert_allclose(integral, closed, rtol=1e-9, atol=1e-12)


def test_predictor_matrices_accepts_lists():
    exponential, integral = predictor_matrices([[0, 1], [0, 0]], [[0], [1]], 2.0)
    assert_allclose(exponential, [[1, 2], [0, 1]], atol=1e-14)
    assert_allclose(integral, [[2.0], [2.0]], atol=1e-14)  # [T^2/2, T]


@pytest.mark.parametrize("plant", [trivial_system(1, 2), trivial_system(2, 1),
                                   random_plant(3, 3, 1), random_plant(4, 4, 2)],
                         ids=["chain12", "chain21", "random31", "random42"])
@pytest.mark.parametrize("horizon", [0.5, 1.7])
def test_predict_against_integration(plant, horizon):
    A, B, C = (np.asarray(M, dtype=float) for M in plant)
    rng = np.random.default_rng(11)
    nr = LinearNR(A, B, C, 5.0, horizon)
    for _ in range(3):
        x = rng.standard_normal(A.shape[0])
        u = rng.standard_normal(B.shape[1])
        assert_allclose(nr.predict(x, u), predict_by_integration(A, B, C, x, u, horizon),
                        rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize("seed", [5, 6])
def test_paper_printed_predictor_has_extra_inverse(seed):
    # the paper prints ŷ = C e^{AT} x + C A^{-1} ∫_0^T e^{A(T-τ)} dτ B u; the integral
    # alone already equals A^{-1}(e^{AT} - I), so the printed form carries an extra A^{-1}
    A, B, C = random_plant(seed, 3, 1)
    horizon = 0.8
    x, u = np.array([0.3, -1.0, 0.5]), np.array([1.2])
    nr = LinearNR(A, B, C, 2.0, horizon)
    truth = predict_by_integration(A, B, C, x, u, horizon)
    reversed_integral, _ = scipy.integrate.quad_vec(
        lambda tau: scipy.linalg.expm(A * (horizon - tau)), 0, horizon, epsabs=1e-13,
        epsrel=1e-12)
    free = C @ scipy.linalg.expm(A * horizon) @ x
    printed = free + C @ np.linalg.solve(A, reversed_integral) @ B @ u
    corrected = free + C @ reversed_integral @ B @ u
    correct_form = free + C @ np.linalg.solve(A, scipy.linalg.expm(A * horizon)
                                              - np.eye(3)) @ B @ u
    assert_allclose(corrected, truth, rtol=1e-9)
    assert_allclose(correct_form, truth, rtol=1e-9)
    assert_allclose(nr.predict(x, u), truth, rtol=1e-9)
    assert not np.allclose(printed, truth, rtol=1e-3)


@pytest.mark.parametrize("A, B", [
    (trivial_system(1, 2)[0], trivial_system(1, 2)[1]),
    (trivial_system(2, 1)[0], trivial_system(2, 1)[1]),
    (np.array([[0, 1], [-2, -3]]), np.array([[0], [1]])),
    (np.array([[-1, 2], [0, -3]]), np.array([[1, 0], [1, 1]])),
], ids=["chain12", "chain21", "companion", "triangular"])
def test_predictor_matrices_symbolic_matches_numeric(A, B):
    exponential, integral = predictor_matrices(sp.Matrix(A), sp.Matrix(B), T)
    assert isinstance(exponential, sp.MatrixBase)
    sample = 0.7
    numeric_exp = np.array(exponential.subs(T, sample).evalf(), dtype=float)
    numeric_int = np.array(integral.subs(T, sample).evalf(), dtype=float)
    assert_allclose(numeric_exp, scipy.linalg.expm(A * sample), rtol=1e-12, atol=1e-14)
    assert_allclose(numeric_int, integral_by_quadrature(A.astype(float), B, sample),
                    rtol=1e-10, atol=1e-13)


def test_predictor_matrices_bad_horizon():
    A, B, _ = trivial_system(1, 1)
    for bad in (0, -1.0, math.inf, math.nan, sp.Symbol("t")):
        with pytest.raises(ValueError, match=r"\bT\b"):
            predictor_matrices(A, B, bad)


# ---------------------------------------------------------------------------
# LinearNR.u_dot, augmented_matrix, closed_loop


PLANTS = [
    ("chain13", trivial_system(1, 3)),
    ("chain22", trivial_system(2, 2)),
    ("stabilised", stabilised_chain(1, [1, 5, 10, 10, 5])),
    ("random31", random_plant(21, 3, 1)),
    ("random42", random_plant(22, 4, 2)),
    ("random63", random_plant(23, 6, 3)),
]


@pytest.mark.parametrize("plant", [p for _, p in PLANTS], ids=[i for i, _ in PLANTS])
@pytest.mark.parametrize("a, horizon", [(3.0, 0.6), (40.0, 1.5)])
def test_augmented_matrix_reproduces_dynamics(plant, a, horizon):
    A, B, C = (np.asarray(M, dtype=float) for M in plant)
    n, m = B.shape
    gain = C @ integral_by_quadrature(A, B, horizon)
    free = C @ scipy.linalg.expm(A * horizon)
    rng = np.random.default_rng(99)
    nr = LinearNR(A, B, C, a, horizon)
    M = augmented_matrix(A, B, C, a, horizon)
    assert M.shape == (n + m, n + m)
    # blocks of eq. (augmented_state_evolution), built independently
    assert_allclose(M[:n, :n], A, atol=0)
    assert_allclose(M[:n, n:], B, atol=0)
    assert_allclose(M[n:, :n], -a * np.linalg.solve(gain, free), rtol=1e-8, atol=1e-8)
    assert_allclose(M[n:, n:], -a * np.eye(m), rtol=1e-12)
    for _ in range(3):
        x, u, r = rng.standard_normal(n), rng.standard_normal(m), rng.standard_normal(m)
        u_dot = a * np.linalg.solve(gain, r - free @ x - gain @ u)
        assert_allclose(nr.u_dot(x, u, r), u_dot, rtol=1e-8, atol=1e-8)
        r_term = np.concatenate([np.zeros(n), a * np.linalg.solve(gain, r)])
        assert_allclose(M @ np.concatenate([x, u]) + r_term,
                        np.concatenate([A @ x + B @ u, u_dot]), rtol=1e-8, atol=1e-8)


def test_u_dot_zero_when_prediction_on_reference():
    # r(t+T) = ŷ(t+T) (by independent integration) -> the controller is at rest
    A, B, C = random_plant(31, 4, 2)
    x, u = np.array([1.0, -0.5, 0.2, 0.3]), np.array([0.4, -1.1])
    r = predict_by_integration(A, B, C, x, u, 0.9)
    assert_allclose(LinearNR(A, B, C, 7.0, 0.9).u_dot(x, u, r), 0, atol=1e-8)


@pytest.mark.parametrize("plant", [p for _, p in PLANTS], ids=[i for i, _ in PLANTS])
@pytest.mark.parametrize("a, horizon", [(2.0, 0.5), (25.0, 1.2)])
def test_closed_loop_poles_are_augmented_eigenvalues(plant, a, horizon):
    nr = LinearNR(*plant, a, horizon)
    loop = nr.closed_loop()
    assert isinstance(loop, control.InputOutputSystem)
    n, m = np.asarray(plant[1]).shape
    assert loop.ninputs == m and loop.noutputs == 2 * m and loop.nstates == n + m
    assert_same_spectrum(loop.poles(), np.linalg.eigvals(nr.augmented_matrix()),
                         rtol=1e-6, atol=1e-7)
    # at any equilibrium u' = 0, i.e. ŷ(t+T) = r(t+T): unit static gain from r to ŷ
    static = control.ss(loop).dcgain()
    assert_allclose(static[m:, :], np.eye(m), atol=1e-6)


def test_closed_loop_symbolic_raises():
    A, B, C = trivial_system(1, 1)
    with pytest.raises(ValueError, match="numeric"):
        LinearNR(A, B, C, alpha, T).closed_loop()


def test_linear_nr_symbolic_matches_numeric():
    A, B, C = trivial_system(1, 2)
    symbolic = LinearNR(A, B, C, alpha, T)
    assert symbolic.symbolic
    M = symbolic.augmented_matrix().subs({alpha: 9, T: sp.Rational(3, 4)})
    assert_allclose(np.array(M.evalf(), dtype=float),
                    LinearNR(A, B, C, 9.0, 0.75).augmented_matrix(), rtol=1e-12, atol=1e-12)
    # Appendix: last row = -α (k+1)!/T^{k+1} [1, T, T^2/2], then -α
    expected = [-alpha * 6 / T**3, -alpha * 6 / T**2, -alpha * 3 / T, -alpha]
    assert all(sp.simplify(e - g) == 0
               for e, g in zip(expected, symbolic.augmented_matrix()[3, :], strict=True))


# ---------------------------------------------------------------------------
# §III-B's modified law: u' = G^{-1}(α e - C e^{AT}(A x + B u))


@pytest.mark.parametrize("m, k", [(m, k) for m in (1, 2) for k in range(5)])
def test_modified_spectrum_is_minus_alpha_and_roots_of_p0(m, k):
    """Trivial chain: spec = {-α (m times)} ∪ roots of P_0, P_0 the α-free part of the
    plain loop's P_α: (Σ_{i<=k+1} (sT)^i / i!)^m up to a constant (Appendix, by hand)."""
    a, horizon = 2.5, 0.7
    A, B, C = trivial_system(m, k)
    taylor = [horizon**i / math.factorial(i) for i in range(k + 1, -1, -1)]
    expected = np.concatenate([np.full(m, -a), np.tile(np.roots(taylor), m)])
    nr = LinearNR(A, B, C, a, horizon)
    assert_same_spectrum(np.linalg.eigvals(nr.augmented_matrix(modified=True)), expected,
                         rtol=1e-6, atol=1e-6)
    loop = nr.closed_loop(modified=True)
    assert loop.nstates == m * (k + 2)
    assert_same_spectrum(loop.poles(), expected, rtol=1e-6, atol=1e-6)
    # not the plain loop's spectrum (the keyword reaches the matrices)
    plain = np.linalg.eigvals(nr.augmented_matrix())
    assert not np.allclose(np.sort_complex(plain), np.sort_complex(expected), atol=1e-3)


@pytest.mark.parametrize("plant", [p for _, p in PLANTS], ids=[i for i, _ in PLANTS])
def test_modified_error_decays_at_alpha(plant):
    """Constant r: ė = -α e along the loop, i.e. e(t) = e^{-αt} e(0) (solve_ivp, any plant)."""
    A, B, C = (np.asarray(M, dtype=float) for M in plant)
    n, m = B.shape
    a, horizon = 1.5, 0.8
    gain = C @ integral_by_quadrature(A, B, horizon)
    free = C @ scipy.linalg.expm(A * horizon)
    rng = np.random.default_rng(7)
    r, state0 = rng.standard_normal(m), 0.3 * rng.standard_normal(n + m)
    nr = LinearNR(A, B, C, a, horizon)

    def error(state):
        return r - free @ state[:n] - gain @ state[n:]

    def by_u_dot(_, state):
        x, u = state[:n], state[n:]
        return np.concatenate([A @ x + B @ u, nr.u_dot(x, u, r, modified=True)])

    M = nr.augmented_matrix(modified=True)
    r_term = np.concatenate([np.zeros(n), a * np.linalg.solve(gain, r)])
    times = np.linspace(0.0, 2.0, 21)
    for rate in (by_u_dot, lambda _, state: M @ state + r_term):
        solution = scipy.integrate.solve_ivp(rate, (0, times[-1]), state0, t_eval=times,
                                             method="DOP853", rtol=1e-11, atol=1e-12)
        errors = np.array([error(state) for state in solution.y.T])
        assert_allclose(errors, np.exp(-a * times)[:, None] * error(state0), rtol=1e-6,
                        atol=1e-8)
    # the plain law does not do this (its ė also carries the drift)
    x, u = state0[:n], state0[n:]
    plain_e_dot = -free @ (A @ x + B @ u) - gain @ nr.u_dot(x, u, r)
    assert not np.allclose(plain_e_dot, -a * error(state0), atol=1e-6)
    # the python-control loop: ŷ tracks the same error, unit static gain r -> ŷ
    loop = nr.closed_loop(modified=True)
    response = control.forced_response(loop, times, np.tile(r[:, None], len(times)), X0=state0)
    assert_allclose(r[:, None] - response.outputs[m:], np.exp(-a * times) * error(state0)[:, None],
                    rtol=1e-6, atol=1e-8)
    assert_allclose(control.ss(loop).dcgain()[m:, :], np.eye(m), atol=1e-6)


def test_modified_symbolic_matches_numeric():
    """Symbolic u_dot/augmented_matrix(modified=True) = numeric at a sample point; the
    chain m = 1, k = 1 by hand: u' = (2/T²)(α(r - y - Tẏ - T²u/2) - ẏ - Tu)."""
    A, B, C = trivial_system(1, 2)
    symbolic = LinearNR(A, B, C, alpha, T)
    values = {alpha: 9, T: sp.Rational(3, 4)}
    M = symbolic.augmented_matrix(modified=True).subs(values)
    numeric = LinearNR(A, B, C, 9.0, 0.75)
    assert_allclose(np.array(M.evalf(), dtype=float), numeric.augmented_matrix(modified=True),
                    rtol=1e-12, atol=1e-12)
    x, u, r = np.array([0.3, -1.2, 0.5]), np.array([0.7]), np.array([2.0])
    u_dot = symbolic.u_dot(sp.Matrix(x), sp.Matrix(u), sp.Matrix(r), modified=True).subs(values)
    assert_allclose(np.array(u_dot.evalf(), dtype=float).ravel(),
                    numeric.u_dot(x, u, r, modified=True), rtol=1e-12)
    A, B, C = trivial_system(1, 1)
    y, y_dot, nu, rho = sp.symbols("y ydot nu rho", real=True)
    by_hand = 2 / T**2 * (alpha * (rho - y - T * y_dot - T**2 * nu / 2) - y_dot - T * nu)
    got = LinearNR(A, B, C, alpha, T).u_dot(sp.Matrix([y, y_dot]), sp.Matrix([nu]),
                                            sp.Matrix([rho]), modified=True)
    assert sp.simplify(got[0] - by_hand) == 0


@pytest.mark.parametrize("bad", [0, -1.0, -0.5, math.inf, math.nan, sp.Symbol("a")])
def test_bad_alpha(bad):
    A, B, C = trivial_system(1, 1)
    with pytest.raises(ValueError, match=r"\balpha\b"):
        LinearNR(A, B, C, bad, 1.0)
    with pytest.raises(ValueError, match=r"\balpha\b"):
        augmented_matrix(A, B, C, bad, 1.0)


@pytest.mark.parametrize("bad", [0, -2.0, math.inf, -math.inf, math.nan, sp.Symbol("t")])
def test_bad_horizon(bad):
    A, B, C = trivial_system(1, 1)
    with pytest.raises(ValueError, match=r"\bT\b"):
        LinearNR(A, B, C, 1.0, bad)


@pytest.mark.parametrize("name, A, B, C", [
    ("A", np.zeros((3, 2)), np.zeros((3, 1)), np.zeros((1, 2))),
    ("A", np.zeros(3), np.zeros((3, 1)), np.zeros((1, 3))),
    ("B", np.eye(3), np.ones((2, 1)), np.ones((1, 3))),
    ("B", np.eye(3), np.ones(3), np.ones((1, 3))),
    ("C", np.eye(3), np.ones((3, 1)), np.ones((1, 2))),
    ("C", np.eye(3), np.ones((3, 1)), np.ones((2, 3))),
    ("C", np.eye(3), np.ones((3, 2)), np.ones(3)),
])
def test_bad_shapes(name, A, B, C):
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        LinearNR(A, B, C, 1.0, 1.0)


@pytest.mark.parametrize("A, B, C", [
    # C orthogonal to the directions the input reaches: decoupled modes
    (np.diag([-1.0, -2.0]), np.array([[1.0], [0.0]]), np.array([[0.0, 1.0]])),
    # a chain whose output is a state the input never reaches
    (np.array([[0.0, 1.0, 0], [0, 0, 0], [0, 0, -1]]), np.array([[0.0], [1.0], [0]]),
     np.array([[0.0, 0, 1]])),
    # two outputs measuring the same thing: rank-deficient gain
    (trivial_system(2, 1)[0], trivial_system(2, 1)[1], np.array([[1, 0, 0, 0], [1, 0, 0, 0]])),
])
def test_singular_input_gain(A, B, C):
    with pytest.raises(ValueError, match="singular"):
        LinearNR(A, B, C, 1.0, 1.0)
    with pytest.raises(ValueError, match="singular"):
        LinearNR(sp.Matrix(A).applyfunc(sp.nsimplify), sp.Matrix(B), sp.Matrix(C), alpha, T)


# ---------------------------------------------------------------------------
# characteristic_polynomial, p_alpha


CHAR_CASES = [
    ("chain11", trivial_system(1, 1)),
    ("chain21", trivial_system(2, 1)),
    ("companion", (np.array([[0, 1], [-2, -3]]), np.array([[0], [1]]), np.array([[1, 0]]))),
    ("mimo", (np.array([[-1, 1, 0], [0, -2, 1], [0, 0, 1]]), np.array([[1, 0], [0, 0], [0, 1]]),
              np.array([[1, 0, 0], [0, 1, 1]]))),
    ("stabilised", stabilised_chain(1, [2, 3])),
]


@pytest.mark.parametrize("plant", [p for _, p in CHAR_CASES], ids=[i for i, _ in CHAR_CASES])
@pytest.mark.parametrize("a, horizon", [(3.0, 0.5), (20.0, 1.25)])
def test_characteristic_polynomial_vs_numpy(plant, a, horizon):
    A, B, C = plant
    poly = characteristic_polynomial(A, B, C)
    assert poly.gens == (s,)
    coeffs = [float(c.subs({alpha: a, T: horizon})) for c in poly.all_coeffs()]
    # numpy: det(sI - M) of the numeric augmented matrix, M built independently
    A, B, C = (np.asarray(M, dtype=float) for M in plant)
    n, m = B.shape
    gain = C @ integral_by_quadrature(A, B, horizon)
    M = np.block([[A, B], [-a * np.linalg.solve(gain, C @ scipy.linalg.expm(A * horizon)),
                           -a * np.eye(m)]])
    assert_allclose(coeffs, np.poly(M), rtol=1e-7, atol=1e-7 * np.abs(np.poly(M)).max())


@pytest.mark.parametrize("plant", [p for _, p in CHAR_CASES], ids=[i for i, _ in CHAR_CASES])
def test_q_is_binomial_for_any_plant(plant):
    # by hand: as s -> oo, (sI - A)^{-1} = O(1/s), so the top term of the coefficient of
    # α^{m-i} in det(sI - A) det((s + α) I + α G^{-1} C e^{AT} (sI - A)^{-1} B) is
    # binom(m, i) s^{n+i}: Q = (s + 1)^m whatever A, B, C (P_0 is what decides)
    A, B, C = plant
    n, m = np.asarray(B).shape
    poly = characteristic_polynomial(A, B, C)
    assert sp.expand(q_polynomial(poly, m, n).as_expr() - (s + 1) ** m) == 0


def test_characteristic_polynomial_numeric_horizon():
    A, B, C = trivial_system(1, 2)
    poly = characteristic_polynomial(A, B, C, sp.Rational(1, 2))
    # s^4 + α (3!/T^3)(T^3 s^3/6 + T^2 s^2/2 + T s + 1) = s^4 + α (s^3 + 3/T s^2 + 6/T^2 s
    # + 6/T^3), with T = 1/2: s^4 + α s^3 + 6 α s^2 + 24 α s + 48 α
    expected = s**4 + alpha * s**3 + 6 * alpha * s**2 + 24 * alpha * s + 48 * alpha
    assert sp.expand(poly.as_expr() - expected) == 0


@pytest.mark.parametrize("m, k", ORDERS)
def test_characteristic_polynomial_equals_appendix_closed_form(m, k):
    A, B, C = trivial_system(m, k)
    poly = characteristic_polynomial(A, B, C)
    series = sum((T * s) ** i / sp.factorial(i) for i in range(k + 2))
    closed = (s ** (k + 2) + alpha * sp.factorial(k + 1) / T ** (k + 1) * series) ** m
    assert sp.expand(poly.as_expr() - closed) == 0
    assert sp.expand(poly.as_expr() - p_alpha(m, k)) == 0
    assert poly.degree() == m * (k + 2)


def test_p_alpha_by_hand():
    # k = 1, m = 1: s^3 + α (2/T^2)(1 + T s + T^2 s^2 / 2)
    expected = s**3 + alpha * s**2 + 2 * alpha / T * s + 2 * alpha / T**2
    assert sp.expand(p_alpha(1, 1) - expected) == 0
    # k = 0, m = 2: (s^2 + α s + α/T)^2
    assert sp.expand(p_alpha(2, 0) - (s**2 + alpha * s + alpha / T) ** 2) == 0


@pytest.mark.parametrize("m, k, name", [(0, 1, "m"), (1, -1, "k"), (1.0, 1, "m"), (1, 2.5, "k")])
def test_p_alpha_bad_input(m, k, name):
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        p_alpha(m, k)


# ---------------------------------------------------------------------------
# p_terms, q_polynomial


@pytest.mark.parametrize("m, k", ORDERS)
def test_p_terms_and_q_for_the_chain(m, k):
    poly = p_alpha(m, k)
    terms = p_terms(poly, m)
    assert len(terms) == m + 1
    c = sp.factorial(k + 1) / T ** (k + 1)
    series = sum((s * T) ** i / sp.factorial(i) for i in range(k + 2))
    # P_0 = ((k+1)!/T^{k+1} Σ (sT)^i/i!)^m
    assert sp.expand(terms[0].as_expr() - (c * series) ** m) == 0
    # P_i = binom(m, i) s^{(k+2) i} (c Σ)^{m-i}  (binomial expansion in α)
    for i, term in enumerate(terms):
        expected = sp.binomial(m, i) * s ** ((k + 2) * i) * (c * series) ** (m - i)
        assert sp.expand(term.as_expr() - expected) == 0
    # Q = (s + 1)^m
    Q = q_polynomial(poly, m, m * (k + 1))
    assert sp.expand(Q.as_expr() - (s + 1) ** m) == 0
    # characteristic_polynomial's Poly is accepted as well as the expression
    assert sp.expand(p_terms(sp.Poly(poly, s), m)[0].as_expr() - (c * series) ** m) == 0


def test_p_terms_degree_too_high():
    with pytest.raises(ValueError, match=r"\bm\b"):
        p_terms(p_alpha(2, 1), 1)


def test_q_polynomial_by_hand():
    # P_α = s^3 + α(s^2 + 2 s) + α^2 (3 s + 1), m = 2, n = 1:
    # P̃_0 = 3 s, P̃_1 = s^2, P̃_2 = s^3 -> Q = (s^3 + s^2 + 3 s)/s = s^2 + s + 3
    poly = s**3 + alpha * (s**2 + 2 * s) + alpha**2 * (3 * s + 1)
    assert sp.expand(q_polynomial(poly, 2, 1).as_expr() - (s**2 + s + 3)) == 0
    assert sp.expand(p_terms(poly, 2)[0].as_expr() - (3 * s + 1)) == 0


@pytest.mark.parametrize("k", range(9))
def test_p0_hurwitz_iff_k_at_most_3(k):
    # P_0 ∝ (Σ_{i<=k+1} (sT)^i/i!)^m: roots are those of the truncated exponential
    # series (scaled by 1/T); numpy roots decide, independently of is_hurwitz
    taylor = [1 / math.factorial(i) for i in range(k + 1, -1, -1)]
    hurwitz = np.roots(taylor).real.max() < 0
    assert hurwitz == (k <= 3)
    for horizon in (0.5, 2.0):
        P0 = sp.Poly(p_terms(p_alpha(1, k), 1)[0].as_expr().subs(T, horizon), s)
        roots = np.roots([float(c) for c in P0.all_coeffs()])
        assert (roots.real.max() < 0) == hurwitz


# ---------------------------------------------------------------------------
# sufficient_condition and α-stability


@pytest.mark.parametrize("m, k, horizon", [(1, k, h) for k in range(7) for h in (0.5, 2.0)]
                         + [(2, k, 1.0) for k in range(6)] + [(3, 3, 1.0), (3, 4, 1.0)])
def test_sufficient_condition_trivial_chain(m, k, horizon):
    assert sufficient_condition(*trivial_system(m, k), horizon) == (k <= 3)


@pytest.mark.parametrize("horizon", [math.sqrt(2) / 2, math.pi, 0.1])
def test_sufficient_condition_float_horizons(horizon):
    # floats that nsimplify turns into sqrt(2)/2 or pi must still work
    assert sufficient_condition(*trivial_system(1, 2), horizon) is True
    assert sufficient_condition(*trivial_system(1, 4), horizon) is False


@pytest.mark.parametrize("k", [0, 1, 2, 3])
def test_trivial_chain_alpha_stable_for_large_alpha(k):
    A, B, C = trivial_system(2, k)
    for a in (1e2, 1e3, 1e4):
        assert np.linalg.eigvals(augmented_matrix(A, B, C, a, 1.0)).real.max() < 0


@pytest.mark.parametrize("k", [4, 5])
def test_trivial_chain_unstable_for_large_alpha(k):
    # P_0 not Hurwitz: m of the roots tend to its RHP roots as α grows
    A, B, C = trivial_system(1, k)
    for a in (1e2, 1e3, 1e4):
        assert np.linalg.eigvals(augmented_matrix(A, B, C, a, 1.0)).real.max() > 0


@pytest.mark.parametrize("m", [1, 2])
@pytest.mark.parametrize("horizon", [1.0, 2.0])
def test_remark_stabilised_chain_k4(m, horizon):
    # gains from (s+1)^5 = s^5 + 5 s^4 + 10 s^3 + 10 s^2 + 5 s + 1: [K_1, ..., K_5]
    A, B, C = stabilised_chain(m, [1, 5, 10, 10, 5])
    assert_allclose(np.linalg.eigvals(A), -1, atol=2e-2)  # (s+1)^5, quintuple root
    assert sufficient_condition(A, B, C, horizon) is True
    for a in (1e2, 1e3, 1e4, 1e5):
        assert np.linalg.eigvals(augmented_matrix(A, B, C, a, horizon)).real.max() < 0


def test_remark_stabilised_chain_k4_short_horizon_fails():
    # the Remark's gains do not help for every T: at T = 0.1 the condition fails and,
    # consistently, the loop is unstable for large α
    A, B, C = stabilised_chain(1, [1, 5, 10, 10, 5])
    assert sufficient_condition(A, B, C, 0.1) is False
    for a in (1e2, 1e4):
        assert np.linalg.eigvals(augmented_matrix(A, B, C, a, 0.1)).real.max() > 0


def test_sufficient_condition_bad_input():
    A, B, C = trivial_system(1, 1)
    for bad in (0, -1, math.inf, math.nan):
        with pytest.raises(ValueError, match=r"\bT\b"):
            sufficient_condition(A, B, C, bad)
    with pytest.raises(ValueError, match=r"^C\b"):
        sufficient_condition(A, B, np.ones((1, 3)), 1.0)


# ---------------------------------------------------------------------------
# alpha_threshold


def test_alpha_threshold_k0_and_large_k():
    assert alpha_threshold(0, 1.0) == 0
    assert alpha_threshold(0, 3.0) == 0
    for k in range(4, 7):
        assert alpha_threshold(k, 1.0) == math.inf
        assert alpha_threshold(k, 0.2) == math.inf


@pytest.mark.parametrize("k", [1, 2, 3])
@pytest.mark.parametrize("horizon", [0.25, 1.0, 3.0])
def test_alpha_threshold_numerically(k, horizon):
    a = alpha_threshold(k, horizon)
    assert 0 < a < math.inf
    A, B, C = trivial_system(1, k)
    for factor in (1 + 1e-4, 1.1, 10.0, 1e3):
        assert chain_polynomial_roots(k, a * factor, horizon).real.max() < 0
        assert np.linalg.eigvals(augmented_matrix(A, B, C, a * factor, horizon)).real.max() < 0
    for factor in (1 - 1e-4, 0.9):
        assert chain_polynomial_roots(k, a * factor, horizon).real.max() > 0
        assert np.linalg.eigvals(augmented_matrix(A, B, C, a * factor, horizon)).real.max() > 0


@pytest.mark.parametrize("m", [1, 2])
@pytest.mark.parametrize("horizon", [0.1, 1.0, 7.0])
def test_alpha_threshold_k0_stable_for_every_alpha(m, horizon):
    # k = 0: s^2 + α s + α/T is Hurwitz for every α > 0, so the threshold is 0
    assert alpha_threshold(0, horizon) == 0
    A, B, C = trivial_system(m, 0)
    for a in (1e-3, 0.1, 1.0, 1e3):
        assert chain_polynomial_roots(0, a, horizon).real.max() < 0
        loop = LinearNR(A, B, C, a, horizon).closed_loop()
        assert np.linalg.eigvals(np.asarray(loop.A, dtype=float)).real.max() < 0


def bisect_threshold(k, horizon, low=1e-6, high=1e6, steps=80):
    """α where the numpy roots of the hand-built P_α cross the imaginary axis (bisection)."""
    assert chain_polynomial_roots(k, low, horizon).real.max() > 0
    assert chain_polynomial_roots(k, high, horizon).real.max() < 0
    for _ in range(steps):
        middle = math.sqrt(low * high)
        if chain_polynomial_roots(k, middle, horizon).real.max() < 0:
            high = middle
        else:
            low = middle
    return high


@pytest.mark.parametrize("k", [1, 2, 3])
def test_alpha_threshold_times_T_is_constant(k):
    # α* T is the same number β_k for every T, and it is where numpy's roots cross
    bisected = bisect_threshold(k, 1.0)
    for horizon in (0.1, 0.5, 1.0, 4.0, 30.0):
        assert_allclose(alpha_threshold(k, horizon) * horizon, bisected, rtol=1e-8)


def test_alpha_threshold_hand_values():
    # k = 1: s^3 + α s^2 + 2α/T s + 2α/T^2, a1 a2 > a0 a3 <=> α T > 1
    assert_allclose(alpha_threshold(1, 2.0), 0.5, rtol=1e-12)
    # k = 2 (T = 1): s^4 + β s^3 + 3β s^2 + 6β s + 6β; Routh: 3β - 6 > 0, 12β^2 - 36β > 0
    assert_allclose(alpha_threshold(2, 1.0), 3.0, rtol=1e-12)
    # k = 3 (T = 1): s^5 + β s^4 + 4β s^3 + 12β s^2 + 24β s + 24β; Routh's first column
    # 1, β, 4β - 12, 6β(β - 5)/(β - 3), 8(β^2 - 6β - 3)/(β - 5), 24β: β > 3 + 2√3
    assert_allclose(alpha_threshold(3, 1.0), 3 + 2 * math.sqrt(3), rtol=1e-12)


def test_alpha_threshold_symbolic_horizon():
    assert sp.simplify(alpha_threshold(1, T) - 1 / T) == 0
    assert alpha_threshold(5, T) == sp.oo


@pytest.mark.parametrize("k", [-1, 1.5, 2.0, "1", None])
def test_alpha_threshold_bad_k(k):
    with pytest.raises(ValueError, match=r"\bk\b"):
        alpha_threshold(k, 1.0)


@pytest.mark.parametrize("horizon", [0, -1.0, math.inf, math.nan, sp.Symbol("t")])
def test_alpha_threshold_bad_horizon(horizon):
    with pytest.raises(ValueError, match=r"\bT\b"):
        alpha_threshold(1, horizon)
