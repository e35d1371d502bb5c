"""Property tests (hypothesis) of the linear analysis: flatnr.linear and flatnr.routh.

Every oracle is independent of the code under test: numpy determinants, eigenvalues
and roots, polynomials built exactly from chosen roots, scipy's solve_ivp. The last
part checks that bad arguments (non-finite, non-positive, bool, string, None, complex,
misshapen, symbolic where a number is needed) raise flatnr.ParameterError naming the
argument; the minimal examples hypothesis found are kept as explicit cases.
"""

import math
from fractions import Fraction
from functools import lru_cache

import numpy as np
import pytest
import scipy.integrate
import sympy as sp
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import flatnr
from flatnr import ParameterError

# ---------------------------------------------------------------------------
# strategies and independent oracles


def reals(low, high):
    """Finite floats in [low, high]."""
    return st.floats(low, high, allow_nan=False, allow_infinity=False)


@lru_cache
def p_alpha_function(m, k):
    """flatnr.p_alpha(m, k) as a numeric function of (s, alpha, T)."""
    return sp.lambdify((flatnr.s, flatnr.alpha, flatnr.T), flatnr.p_alpha(m, k), "numpy")


def p_alpha_scale(m, k, a, horizon, radius):
    """Σ |terms| of eq. (Palpha) at |s| = radius: the size rounding errors are measured by.

    The closed form has positive coefficients, so this is the closed form itself at
    the real point s = radius.
    """
    return abs(p_alpha_function(m, k)(radius, a, horizon))


def truncated_exponential(k, horizon):
    """Coefficients (highest first) of (k+1)!/T^{k+1} Σ_{i<=k+1} (sT)^i/i!, monic."""
    return np.array([math.factorial(k + 1) / math.factorial(i) * horizon ** (i - k - 1)
                     for i in range(k + 1, -1, -1)])


def flow(A, B, horizon, x, u):
    """ζ(T) for ζ' = A ζ + B u, ζ(0) = x, u frozen (DOP853)."""
    solution = scipy.integrate.solve_ivp(lambda _, z: A @ z + B @ u, (0.0, horizon), x,
                                         method="DOP853", rtol=1e-11, atol=1e-13)
    assert solution.success
    return solution.y[:, -1]


def input_integral(A, B, horizon):
    """∫_0^T e^{Aτ} dτ B, column by column: the flow from ζ(0) = 0 with u = e_j."""
    n, m = B.shape
    return np.column_stack([flow(A, B, horizon, np.zeros(n), np.eye(m)[j]) for j in range(m)])


def spectral_abscissa(system):
    """Largest real part of the eigenvalues of a python-control state-space system (numpy)."""
    return np.linalg.eigvals(np.asarray(system.A, dtype=float)).real.max()


@st.composite
def plants(draw, max_states=4, max_inputs=2):
    """A random plant (A, B, C), n states, m <= n inputs and outputs.

    Entries are 0 or 0.01 <= |entry| <= 2: tiny nonzero entries (subnormals) give gains
    G below the accuracy of the integrated oracle (see the explicit examples below).
    """
    n = draw(st.integers(1, max_states))
    m = draw(st.integers(1, min(n, max_inputs)))
    entries = st.one_of(st.just(0.0), reals(-2.0, -0.01), reals(0.01, 2.0))
    A = draw(arrays(float, (n, n), elements=entries))
    B = draw(arrays(float, (n, m), elements=entries))
    C = draw(arrays(float, (m, n), elements=entries))
    return A, B, C


rationals = st.fractions(min_value=-5, max_value=5, max_denominator=12)
nonzero_rationals = rationals.filter(lambda q: abs(q) >= Fraction(1, 12))


@st.composite
def rooted_polynomials(draw):
    """(coefficients, roots): an exact rational polynomial and its roots, chosen first.

    Real roots r and complex pairs a ± bi with rational r, a, b (a, r never 0), scaled by
    a nonzero rational leading coefficient. The roots are known exactly, so which of
    them lie in the right half-plane needs no numerical root finder.
    """
    real_roots = draw(st.lists(nonzero_rationals, max_size=4))
    pairs = draw(st.lists(st.tuples(nonzero_rationals, nonzero_rationals), max_size=3))
    assume(real_roots or pairs)
    leading = draw(nonzero_rationals)
    poly = sp.Poly(sp.Rational(leading.numerator, leading.denominator), flatnr.s)
    for r in real_roots:
        poly *= sp.Poly(flatnr.s - sp.Rational(r.numerator, r.denominator), flatnr.s)
    for a, b in pairs:
        a, b = sp.Rational(a.numerator, a.denominator), sp.Rational(b.numerator, b.denominator)
        poly *= sp.Poly(flatnr.s**2 - 2 * a * flatnr.s + a**2 + b**2, flatnr.s)
    real_parts = list(real_roots) + [a for a, _ in pairs for _ in range(2)]
    return poly.all_coeffs(), real_parts


def sign_changes(values):
    signs = [v > 0 for v in values]
    return sum(1 for first, second in zip(signs[:-1], signs[1:], strict=True) if first != second)


# ---------------------------------------------------------------------------
# eq. (Palpha): the Appendix's closed form is det(sI - M)


@settings(max_examples=60, deadline=None, database=None)
@given(m=st.integers(1, 2), k=st.integers(0, 4), a=reals(0.1, 100.0),
       horizon=reals(0.1, 5.0), re=reals(-3.0, 3.0), im=reals(-3.0, 3.0))
def test_p_alpha_is_det_of_the_augmented_matrix(m, k, a, horizon, re, im):
    """P_α(s) of eq. (Palpha) = det(sI - M), M of LinearNR on the chain (numpy det)."""
    point = complex(re, im) / horizon
    M = flatnr.LinearNR(*flatnr.trivial_system(m, k), a, horizon).augmented_matrix()
    determinant = np.linalg.det(point * np.eye(M.shape[0]) - M)
    closed = complex(p_alpha_function(m, k)(point, a, horizon))
    scale = p_alpha_scale(m, k, a, horizon, abs(point))
    assert abs(determinant - closed) <= 1e-9 * scale, (determinant, closed)
    same = flatnr.augmented_matrix(*flatnr.trivial_system(m, k), a, horizon)
    np.testing.assert_array_equal(same, M)


@settings(max_examples=40, deadline=None, database=None)
@given(m=st.integers(1, 2), k=st.integers(0, 4), a=reals(0.1, 50.0), horizon=reals(0.2, 3.0),
       re=reals(-3.0, 3.0), im=reals(-3.0, 3.0))
def test_modified_loop_is_s_plus_alpha_times_p0(m, k, a, horizon, re, im):
    """§III-B's law on the chain: det(sI - M) = (s + α)^m P_0(s), P_0 the truncated
    exponential series of the Appendix to the power m (numpy det)."""
    point = complex(re, im) / horizon
    M = flatnr.LinearNR(*flatnr.trivial_system(m, k), a, horizon).augmented_matrix(modified=True)
    determinant = np.linalg.det(point * np.eye(M.shape[0]) - M)
    P_0 = np.polyval(truncated_exponential(k, horizon), point) ** m
    expected = (point + a) ** m * P_0
    scale = ((abs(point) + a) ** m
             * np.polyval(truncated_exponential(k, horizon), abs(point)) ** m)
    assert abs(determinant - expected) <= 1e-9 * scale, (determinant, expected)


@settings(max_examples=12, deadline=None, database=None)
@given(plant=plants(max_states=3), a=reals(0.5, 20.0), horizon=reals(0.2, 2.0),
       re=reals(-2.0, 2.0), im=reals(-2.0, 2.0))
def test_characteristic_polynomial_is_numpy_poly(plant, a, horizon, re, im):
    """characteristic_polynomial at a float T and numeric α = np.poly of the augmented
    matrix built here from the integrated predictor (any plant); its α^m coefficient P_0
    is det(sI - A) det(I + G^{-1} C e^{AT} (sI - A)^{-1} B) and Q = (s + 1)^m (§II-A)."""
    A, B, C = plant
    n, m = B.shape
    gain = C @ input_integral(A, B, horizon)
    assume(np.linalg.svd(gain, compute_uv=False).min() > 1e-3)
    free = C @ np.column_stack([flow(A, B, horizon, np.eye(n)[j], np.zeros(m))
                                for j in range(n)])
    M = np.block([[A, B], [-a * np.linalg.solve(gain, free), -a * np.eye(m)]])
    poly = flatnr.characteristic_polynomial(A, B, C, horizon)
    coeffs = np.array([float(c.subs(flatnr.alpha, a)) for c in poly.all_coeffs()])
    expected = np.poly(M)
    np.testing.assert_allclose(coeffs, expected, rtol=1e-6,
                               atol=1e-7 * np.abs(expected).max())
    point = complex(re, im)
    assume(np.abs(np.linalg.eigvals(A) - point).min() > 1e-3)     # (sI - A) invertible there
    resolvent = np.linalg.inv(point * np.eye(n) - A)
    P_0 = (np.linalg.det(point * np.eye(n) - A)
           * np.linalg.det(np.eye(m) + np.linalg.solve(gain, free @ resolvent @ B)))
    got = complex(flatnr.p_terms(poly, m)[0].as_expr().subs(flatnr.s, point))
    assert abs(got - P_0) <= 1e-6 * max(1.0, abs(P_0)), (got, P_0)
    Q = flatnr.q_polynomial(poly, m, n)
    assert sp.expand(Q.as_expr() - (flatnr.s + 1) ** m) == 0


# ---------------------------------------------------------------------------
# the Hurwitz test and the Routh table


@settings(max_examples=100, deadline=None, database=None)
@given(case=rooted_polynomials())
def test_is_hurwitz_on_polynomials_with_known_roots(case):
    """is_hurwitz is True exactly when every chosen root has Re < 0 (exact oracle)."""
    coeffs, real_parts = case
    assert flatnr.is_hurwitz(coeffs) is all(r < 0 for r in real_parts)
    floats = [float(c) for c in coeffs]
    # the rounded polynomial keeps its roots off the axis (|Re| >= 1/12, degree <= 10)
    assert flatnr.is_hurwitz(floats) is all(r < 0 for r in real_parts)


@settings(max_examples=100, deadline=None, database=None)
@given(case=rooted_polynomials())
def test_routh_sign_changes_count_rhp_roots(case):
    """Complete Routh table: sign changes of the first column = roots with Re > 0.

    A table that stops at a zero pivot belongs to a polynomial with a root in the closed
    right half-plane (a Hurwitz polynomial has no zero pivot).
    """
    coeffs, real_parts = case
    rows = flatnr.routh_table(coeffs)
    first = [row[0] for row in rows]
    right = sum(1 for r in real_parts if r > 0)
    if len(rows) == len(coeffs) and all(c != 0 for c in first):
        assert sign_changes(first) == right
    else:
        assert right > 0
        assert first[-1] == 0


@settings(max_examples=100, deadline=None, database=None)
@given(coeffs=st.lists(rationals, min_size=2, max_size=8).filter(lambda c: c[0] != 0))
def test_is_hurwitz_agrees_with_numpy_roots(coeffs):
    """Random rational coefficients, roots away from the imaginary axis: is_hurwitz is
    numpy's max Re(root) < 0; the Hurwitz determinants say the same (positive lead)."""
    roots = np.roots([float(c) for c in coeffs])
    assume(len(roots) and np.abs(roots.real).min() > 1e-3 * max(1.0, np.abs(roots).max()))
    exact = [sp.Rational(c.numerator, c.denominator) for c in coeffs]
    stable = bool(roots.real.max() < 0)
    assert flatnr.is_hurwitz(exact) is stable
    positive = exact if exact[0] > 0 else [-c for c in exact]
    assert all(d > 0 for d in flatnr.hurwitz_determinants(positive)) == stable


# ---------------------------------------------------------------------------
# alpha_threshold against the spectrum of the python-control loop


@settings(max_examples=20, deadline=None, database=None)
@given(m=st.integers(1, 2), k=st.integers(1, 3), horizon=reals(0.05, 10.0),
       above=reals(1e-3, 1e3))
def test_alpha_threshold_separates_stable_from_unstable(m, k, horizon, above):
    """Finite threshold α*: the loop is stable at α*(1 + ε) for every ε > 0 drawn and
    unstable at α*(1 - 10⁻³) (numpy eigenvalues of LinearNR(...).closed_loop())."""
    threshold = flatnr.alpha_threshold(k, horizon)
    assert 0 < threshold < math.inf
    plant = flatnr.trivial_system(m, k)
    stable = flatnr.LinearNR(*plant, threshold * (1 + above), horizon).closed_loop()
    unstable = flatnr.LinearNR(*plant, threshold * (1 - 1e-3), horizon).closed_loop()
    assert spectral_abscissa(stable) < 0
    assert spectral_abscissa(unstable) > 0


@settings(max_examples=20, deadline=None, database=None)
@given(m=st.integers(1, 2), k=st.sampled_from([0, 4, 5]), horizon=reals(0.05, 10.0),
       a=reals(1e-2, 1e4))
def test_alpha_threshold_zero_or_infinite(m, k, horizon, a):
    """k = 0: threshold 0 and the loop is stable for every α; k >= 4: threshold ∞ and the
    loop is unstable for every α drawn (P_0 has roots in the right half-plane)."""
    threshold = flatnr.alpha_threshold(k, horizon)
    loop = flatnr.LinearNR(*flatnr.trivial_system(m, k), a, horizon).closed_loop()
    if k == 0:
        assert threshold == 0
        assert spectral_abscissa(loop) < 0
    else:
        assert threshold == math.inf
        assert spectral_abscissa(loop) > 0


# ---------------------------------------------------------------------------
# the predictor is the frozen-input flow


@settings(max_examples=30, deadline=None, database=None)
@given(plant=plants(), horizon=reals(0.05, 2.0), data=st.data())
def test_predictor_is_the_frozen_input_flow(plant, horizon, data):
    """ŷ(t+T) = C ζ(T), ζ' = A ζ + B u with u frozen (solve_ivp); u̇ solves G u̇ = α e."""
    A, B, C = plant
    n, m = B.shape
    gain = C @ input_integral(A, B, horizon)
    assume(np.linalg.svd(gain, compute_uv=False).min() > 1e-3)
    x = data.draw(arrays(float, n, elements=reals(-3.0, 3.0)), label="x")
    u = data.draw(arrays(float, m, elements=reals(-3.0, 3.0)), label="u")
    r = data.draw(arrays(float, m, elements=reals(-3.0, 3.0)), label="r")
    nr = flatnr.LinearNR(A, B, C, 2.5, horizon)
    truth = C @ flow(A, B, horizon, x, u)
    size = 1.0 + np.abs(truth).max()
    np.testing.assert_allclose(nr.predict(x, u), truth, rtol=1e-8, atol=1e-9 * size)
    np.testing.assert_allclose(gain @ nr.u_dot(x, u, r), 2.5 * (r - truth), rtol=1e-7,
                               atol=1e-8 * (size + np.abs(r).max()))
    exponential, integral = flatnr.predictor_matrices(A, B, horizon)
    np.testing.assert_allclose(integral, input_integral(A, B, horizon), rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(exponential @ x, flow(A, B, horizon, x, np.zeros(m)),
                               rtol=1e-8, atol=1e-9 * (1 + np.abs(x).max()))


# ---------------------------------------------------------------------------
# bad arguments: flatnr.ParameterError naming the parameter (house rule)

PLANT = flatnr.trivial_system(1, 1)
not_positive = st.one_of(st.floats(max_value=0.0, allow_nan=False),
                         st.sampled_from([math.nan, math.inf, -math.inf]))
wrong_type = st.sampled_from([True, False, "1", "fast", None, [1.0], 1j])
bad_positive = st.one_of(not_positive, wrong_type)
bad_order = st.one_of(st.integers(max_value=-1), st.floats(allow_nan=True),
                      st.sampled_from([True, False, "1", None, np.float64(1.0)]))
bad_matrix = st.sampled_from([np.full((2, 2), np.nan), np.array([[0.0, np.inf], [0.0, 0.0]]),
                              np.zeros(2), np.zeros((2, 2, 2)), "A", None, [[1, 2], [3]]])

CALLS = {
    ("trivial_system", "m"): lambda bad: flatnr.trivial_system(bad, 1),
    ("trivial_system", "k"): lambda bad: flatnr.trivial_system(1, bad),
    ("p_alpha", "m"): lambda bad: flatnr.p_alpha(bad, 1),
    ("alpha_threshold", "k"): lambda bad: flatnr.alpha_threshold(bad, 1.0),
    ("alpha_threshold", "T"): lambda bad: flatnr.alpha_threshold(1, bad),
    ("LinearNR", "alpha"): lambda bad: flatnr.LinearNR(*PLANT, bad, 1.0),
    ("LinearNR", "T"): lambda bad: flatnr.LinearNR(*PLANT, 1.0, bad),
    ("LinearNR", "A"): lambda bad: flatnr.LinearNR(bad, *PLANT[1:], 1.0, 1.0),
    ("predictor_matrices", "T"): lambda bad: flatnr.predictor_matrices(*PLANT[:2], bad),
    ("sufficient_condition", "T"): lambda bad: flatnr.sufficient_condition(*PLANT, bad),
    ("characteristic_polynomial", "T"): lambda bad: flatnr.characteristic_polynomial(*PLANT,
                                                                                     bad),
}
STRATEGY = {"m": bad_order, "k": bad_order, "alpha": bad_positive, "T": bad_positive,
            "A": bad_matrix}


@settings(max_examples=60, deadline=None, database=None, derandomize=True,
          report_multiple_bugs=False)
@given(call=st.sampled_from(sorted(CALLS)), data=st.data())
def test_bad_arguments_raise_parameter_error(call, data):
    """Non-finite, non-positive, bool, string, None and misshapen arguments of the linear
    analysis raise flatnr.ParameterError whose .parameter is the argument's name."""
    bad = data.draw(STRATEGY[call[1]], label="bad")
    with pytest.raises(ParameterError) as caught:
        CALLS[call](bad)
    assert caught.value.parameter == call[1]


@settings(max_examples=30, deadline=None, database=None, derandomize=True,
          report_multiple_bugs=False)
@given(function=st.sampled_from(["is_hurwitz", "routh_table", "hurwitz_determinants"]),
       poly=st.sampled_from([[1, math.nan, 1], [1, 2, math.inf], [3], [], None, "s + 1",
                             [True, True], np.ones((2, 2))]))
def test_bad_polynomials_raise_parameter_error(function, poly):
    """Bad polynomials raise flatnr.ParameterError with .parameter == "poly"."""
    with pytest.raises(ParameterError) as caught:
        getattr(flatnr, function)(poly)
    assert caught.value.parameter == "poly"


# ---------------------------------------------------------------------------
# the minimal examples of the two properties, kept explicit
#
# Each case: the call and the parameter its ParameterError must name.


def case(call, parameter, name):
    return pytest.param(call, parameter, id=name)


CHAIN_P_ALPHA = flatnr.p_alpha(1, 1)          # s^3 + α s^2 + 2α/T s + 2α/T^2, n = 2
BAD_ARGUMENT_CASES = [
    # out of range
    case(lambda: flatnr.trivial_system(0, 1), "m", "trivial_system(m=0)"),
    case(lambda: flatnr.p_alpha(1, -1), "k", "p_alpha(k=-1)"),
    case(lambda: flatnr.LinearNR(*PLANT, -1.0, 1.0), "alpha", "LinearNR(alpha=-1)"),
    case(lambda: flatnr.LinearNR(*PLANT, 1.0, math.nan), "T", "LinearNR(T=nan)"),
    case(lambda: flatnr.alpha_threshold(1, 0.0), "T", "alpha_threshold(T=0)"),
    case(lambda: flatnr.q_polynomial(CHAIN_P_ALPHA, 1, -1), "n", "q_polynomial(n=-1)"),
    case(lambda: flatnr.q_polynomial(CHAIN_P_ALPHA, 1, 5), "n", "q_polynomial(n=5)"),
    case(lambda: flatnr.p_terms(CHAIN_P_ALPHA, 0), "m", "p_terms(m=0)"),
    # booleans are not numbers: True is not 1, False is not 0
    case(lambda: flatnr.LinearNR(*PLANT, True, 1.0), "alpha", "LinearNR(alpha=True)"),
    case(lambda: flatnr.predictor_matrices(*PLANT[:2], True), "T", "predictor_matrices(T=True)"),
    case(lambda: flatnr.alpha_threshold(True, 1.0), "k", "alpha_threshold(k=True)"),
    case(lambda: flatnr.alpha_threshold(1, True), "T", "alpha_threshold(T=True)"),
    case(lambda: flatnr.trivial_system(1, False), "k", "trivial_system(k=False)"),
    case(lambda: flatnr.trivial_system(True, 1), "m", "trivial_system(m=True)"),
    case(lambda: flatnr.p_alpha(True, 1), "m", "p_alpha(m=True)"),
    case(lambda: flatnr.q_polynomial(CHAIN_P_ALPHA, 1, True), "n", "q_polynomial(n=True)"),
    case(lambda: flatnr.LinearNR(*PLANT, sp.true, 1.0), "alpha", "LinearNR(alpha=sympy.true)"),
    case(lambda: flatnr.stabilised_chain(1, [True, 1]), "gains",
         "stabilised_chain(gains=[True, 1])"),
    case(lambda: flatnr.LinearNR(np.eye(2, dtype=bool), *PLANT[1:], 1.0, 1.0), "A",
         "LinearNR(A bool)"),
    # strings are not numbers, even when float() reads them
    case(lambda: flatnr.LinearNR(*PLANT, "2", 1.0), "alpha", "LinearNR(alpha='2')"),
    case(lambda: flatnr.LinearNR(*PLANT, "fast", 1.0), "alpha", "LinearNR(alpha='fast')"),
    case(lambda: flatnr.LinearNR(*PLANT, 1.0, "1"), "T", "LinearNR(T='1')"),
    case(lambda: flatnr.sufficient_condition(*PLANT, "1"), "T", "sufficient_condition(T='1')"),
    case(lambda: flatnr.characteristic_polynomial(*PLANT, "1"), "T",
         "characteristic_polynomial(T='1')"),
    case(lambda: flatnr.p_terms("s + alpha", 1), "p_alpha_poly", "p_terms(p_alpha_poly=str)"),
    # None, complex, and orders that are not whole numbers
    case(lambda: flatnr.LinearNR(*PLANT, None, 1.0), "alpha", "LinearNR(alpha=None)"),
    case(lambda: flatnr.LinearNR(*PLANT, 1.0, 1j), "T", "LinearNR(T=1j)"),
    case(lambda: flatnr.LinearNR(*PLANT, 1.0, sp.I), "T", "LinearNR(T=sympy.I)"),
    case(lambda: flatnr.p_terms(CHAIN_P_ALPHA, 1.5), "m", "p_terms(m=1.5)"),
    case(lambda: flatnr.q_polynomial(CHAIN_P_ALPHA, 1, 2.0), "n", "q_polynomial(n=2.0)"),
    case(lambda: flatnr.stabilised_chain(1, None), "gains", "stabilised_chain(None)"),
    case(lambda: flatnr.stabilised_chain(1, [1j, 1]), "gains", "stabilised_chain(gains=[1j, 1])"),
    # NaN and inf in matrices and gains
    case(lambda: flatnr.LinearNR(np.full((2, 2), np.nan), *PLANT[1:], 1.0, 1.0), "A",
         "LinearNR(A=nan)"),
    case(lambda: flatnr.LinearNR(PLANT[0], np.array([[0.0], [np.inf]]), PLANT[2], 1.0, 1.0),
         "B", "LinearNR(B=inf)"),
    case(lambda: flatnr.sufficient_condition(*PLANT[:2], np.array([[np.nan, 0.0]]), 1.0), "C",
         "sufficient_condition(C=nan)"),
    case(lambda: flatnr.characteristic_polynomial(sp.Matrix([[0, sp.oo], [0, 0]]), *PLANT[1:]),
         "A", "characteristic_polynomial(A=sympy oo)"),
    case(lambda: flatnr.LinearNR(PLANT[0] + 1j, *PLANT[1:], 1.0, 1.0), "A", "LinearNR(A complex)"),
    case(lambda: flatnr.stabilised_chain(1, [math.nan, 1.0]), "gains",
         "stabilised_chain(gains=[nan, 1])"),
    # wrong shapes
    case(lambda: flatnr.LinearNR(np.zeros((2, 3)), *PLANT[1:], 1.0, 1.0), "A", "LinearNR(A 2x3)"),
    case(lambda: flatnr.LinearNR([[1, 2], [3]], *PLANT[1:], 1.0, 1.0), "A", "LinearNR(A ragged)"),
    case(lambda: flatnr.predictor_matrices(PLANT[0], np.ones((3, 1)), 1.0), "B",
         "predictor_matrices(B 3x1)"),
    case(lambda: flatnr.characteristic_polynomial(*PLANT[:2], np.ones((1, 3)), 1.0), "C",
         "characteristic_polynomial(C 1x3)"),
    case(lambda: flatnr.stabilised_chain(1, [[1, 2]]), "gains", "stabilised_chain(gains=[[1, 2]])"),
    case(lambda: flatnr.stabilised_chain(1, [[1, 2], [3]]), "gains",
         "stabilised_chain(gains ragged)"),
    # a symbol where a number is needed
    case(lambda: flatnr.sufficient_condition(*PLANT, flatnr.T), "T",
         "sufficient_condition(T=symbol)"),
    case(lambda: flatnr.LinearNR(*PLANT, 1.0, sp.Symbol("t")), "T",
         "LinearNR(T=symbol not declared positive)"),
    # bad polynomials
    case(lambda: flatnr.is_hurwitz([3]), "poly", "is_hurwitz([3])"),
    case(lambda: flatnr.is_hurwitz([1, math.inf, 1]), "poly", "is_hurwitz(inf)"),
    case(lambda: flatnr.is_hurwitz([1, math.nan, 1]), "poly", "is_hurwitz(nan)"),
    case(lambda: flatnr.is_hurwitz([True, True]), "poly", "is_hurwitz([True, True])"),
    case(lambda: flatnr.is_hurwitz(None), "poly", "is_hurwitz(None)"),
    case(lambda: flatnr.is_hurwitz([1, None]), "poly", "is_hurwitz([1, None])"),
    case(lambda: flatnr.routh_table(flatnr.s + sp.nan), "poly", "routh_table(s + nan)"),
    case(lambda: flatnr.hurwitz_determinants(1 / flatnr.s), "poly", "hurwitz_determinants(1/s)"),
    case(lambda: flatnr.hurwitz_determinants(np.ones((2, 2))), "poly",
         "hurwitz_determinants(2x2 array)"),
]


@pytest.mark.parametrize("call, parameter", BAD_ARGUMENT_CASES)
def test_bad_argument_examples(call, parameter):
    """Each bad argument raises flatnr.ParameterError naming it."""
    with pytest.raises(ParameterError) as caught:
        call()
    assert caught.value.parameter == parameter


def test_gain_too_small_to_invert_is_refused():
    """A gain G = C ∫e^{Aτ}dτ B whose inverse overflows is singular to working precision:
    LinearNR must refuse it, as it refuses G = 0 (found with the predictor property).
    Here cond(G) = 1, so a condition-number test alone lets it through."""
    gain = 2.2250738585e-311
    with np.errstate(over="ignore"):
        assert np.isinf(1 / np.float64(gain))
    with pytest.raises(ParameterError, match="singular") as caught:
        flatnr.LinearNR(np.zeros((1, 1)), np.ones((1, 1)), np.full((1, 1), gain), 1.0, 1.0)
    assert caught.value.parameter == "C"


def test_gain_of_cancellation_noise_is_refused():
    """A 1x1 gain that is only the rounding error of C ∫e^{Aτ}dτ B is singular to working
    precision: A = 0, T = 1, B = [0.1 + 0.2, -0.3]ᵀ, C = [1, 1], so G = 0.1 + 0.2 - 0.3,
    0 in exact arithmetic and 5.6e-17 in floating point (cond(G) = 1)."""
    B = np.array([[0.1 + 0.2], [-0.3]])
    C = np.ones((1, 2))
    assert 0 < (C @ B)[0, 0] < 1e-16
    with pytest.raises(ParameterError, match="singular") as caught:
        flatnr.LinearNR(np.zeros((2, 2)), B, C, 1.0, 1.0)
    assert caught.value.parameter == "C"


@settings(max_examples=20, deadline=None, database=None)
@given(k=st.integers(0, 5), horizon=st.floats(1e-3, 1e-1), scale=st.floats(1e-150, 1e150))
def test_small_but_exact_gains_are_kept(k, horizon, scale):
    """The chain's gain G = T^{k+1}/(k+1)!·scale is tiny for short horizons, but exact (C
    selects one entry, no cancellation): LinearNR keeps it and G u̇ = α e holds."""
    A, B, C = flatnr.trivial_system(1, k)
    nr = flatnr.LinearNR(A, B * scale, C, 2.0, horizon)
    expected = horizon ** (k + 1) / math.factorial(k + 1) * scale
    assert math.isclose(nr.input_gain[0, 0], expected, rel_tol=1e-9)
    x = np.zeros(k + 1)
    np.testing.assert_allclose(nr.input_gain @ nr.u_dot(x, np.zeros(1), np.ones(1)), [2.0],
                               rtol=1e-9)
