"""Tests of flatnr.routh: Routh table, Hurwitz determinants and the Hurwitz test.

Every expected value comes from numpy's roots, from a hand computation written out
in the test, or from a textbook condition -- never from flatnr itself.
"""

import math

import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose

from flatnr import hurwitz_determinants, is_hurwitz, routh_table, s

# ---------------------------------------------------------------------------
# helpers


def max_real_root(coeffs):
    """Largest real part of the roots of a coefficient list, by numpy (double precision)."""
    return np.roots([complex(sp.N(c, 30)) for c in coeffs]).real.max()


def random_polynomials(count, seed):
    """Seeded random integer polynomials of degree 1..7, highest coefficient first.

    Half have positive coefficients (often Hurwitz), half have mixed signs. Cases with a
    root within 1e-6 of the imaginary axis are dropped, since numpy cannot decide them;
    the exact axis cases are tested separately below.
    """
    rng = np.random.default_rng(seed)
    polys = []
    while len(polys) < count:
        degree = int(rng.integers(1, 8))
        if len(polys) % 2:
            coeffs = rng.integers(1, 7, size=degree + 1)
        else:
            coeffs = rng.integers(-3, 6, size=degree + 1)
            coeffs[0] = int(rng.integers(1, 4))
        if np.abs(np.roots(coeffs).real).min() < 1e-6:
            continue
        polys.append([int(c) for c in coeffs])
    return polys


# ---------------------------------------------------------------------------
# routh_table


def test_routh_table_textbook_example():
    # s^4 + 2 s^3 + 3 s^2 + 4 s + 5, by hand:
    #   s^4 |  1  3  5
    #   s^3 |  2  4  0
    #   s^2 |  (2*3 - 1*4)/2 = 1     (2*5 - 1*0)/2 = 5
    #   s^1 |  (1*4 - 2*5)/1 = -6
    #   s^0 |  (-6*5 - 1*0)/(-6) = 5
    rows = routh_table([1, 2, 3, 4, 5])
    assert [row[0] for row in rows] == [1, 2, 1, -6, 5]
    assert rows[2][:2] == [1, 5]
    # two sign changes in the first column <=> two roots in the right half-plane
    roots = np.roots([1, 2, 3, 4, 5])
    assert np.sum(roots.real > 0) == 2
    assert not is_hurwitz([1, 2, 3, 4, 5])


def test_routh_table_third_order_by_hand():
    # s^3 + 6 s^2 + 11 s + 6 = (s+1)(s+2)(s+3): first column 1, 6, (66-6)/6 = 10, 6
    rows = routh_table((s + 1) * (s + 2) * (s + 3))
    assert [row[0] for row in rows] == [1, 6, 10, 6]
    assert all(isinstance(row[0], sp.Rational) for row in rows)


def test_routh_table_rational_entries_exact():
    # 2 s^2 + s/3 + 1/7: first column 2, 1/3, 1/7 exactly
    rows = routh_table([2, sp.Rational(1, 3), sp.Rational(1, 7)])
    assert [row[0] for row in rows] == [2, sp.Rational(1, 3), sp.Rational(1, 7)]


def test_routh_table_stops_at_zero_pivot():
    # s^3 + s^2 + s + 1: row s^1 is (1*1 - 1*1)/1 = 0 -> the table stops there
    rows = routh_table([1, 1, 1, 1])
    assert len(rows) == 3
    assert rows[-1][0] == 0


def test_routh_table_rejects_irrational():
    with pytest.raises(ValueError, match="rational"):
        routh_table([1, sp.sqrt(2), 1])


# ---------------------------------------------------------------------------
# is_hurwitz against numpy roots


@pytest.mark.parametrize("coeffs", random_polynomials(300, seed=20240611))
def test_is_hurwitz_random_integer(coeffs):
    assert is_hurwitz(coeffs) == bool(max_real_root(coeffs) < 0)


def test_random_sample_has_both_outcomes():
    # is_hurwitz gives both answers on the sample above (a constant answer fails here)
    outcomes = [is_hurwitz(c) for c in random_polynomials(300, seed=20240611)]
    assert 50 < sum(outcomes) < 250


@pytest.mark.parametrize("coeffs", [
    [1, 1, 2, 2, 3],           # zero pivot in row s^2, two roots in the RHP
    [1, 1, 1, 1],              # (s+1)(s^2+1): roots on the imaginary axis
    [1, 2, 2, 4, 11, 10],      # textbook epsilon example, two roots in the RHP
    [1, 0, 1],                 # s^2 + 1
    [1, 0, 3, 2],              # missing coefficient
    [1, 2, 0],                 # root at 0
    [1, 0, 0, 0, 0],           # s^4
    [1, 2, 3, 6, 2, 4],        # zero pivot in row s^3 (2*3 - 1*6 = 0)
])
def test_is_hurwitz_zero_pivots_and_axis_roots(coeffs):
    assert max_real_root(coeffs) > -1e-6  # numpy agrees: not in the open LHP
    assert is_hurwitz(coeffs) is False


@pytest.mark.parametrize("n", range(1, 9))
def test_is_hurwitz_binomial(n):
    # (s+1)^n is Hurwitz; -(s+1)^n too (same roots); (s-1)(s+1)^(n-1) is not
    coeffs = [math.comb(n, i) for i in range(n + 1)]
    assert is_hurwitz(coeffs) is True
    assert is_hurwitz([-c for c in coeffs]) is True
    assert is_hurwitz(sp.expand((s - 1) * (s + 1) ** (n - 1))) is False


@pytest.mark.parametrize("coeffs, expected", [
    ([1.0, 0.5, 0.0625], True),          # (s + 0.25)^2
    ([1, 0.1, 0.3, 0.02], True),         # a1 a2 = 0.03 > a0 a3 = 0.02
    ([1, 0.1, 0.1, 0.02], False),        # a1 a2 = 0.01 < a0 a3 = 0.02
    ([2.5, -0.5, 1.0], False),
    (np.array([1.0, 3.0, 3.0, 1.0]), True),
    (np.array([1, 3, 3, 1], dtype=np.int64), True),
])
def test_is_hurwitz_float_coefficients(coeffs, expected):
    assert (max_real_root(coeffs) < 0) == expected
    assert is_hurwitz(coeffs) is expected


@pytest.mark.parametrize("expr, expected", [
    ((s + sp.sqrt(2)) * (s + sp.exp(-1)), True),
    (s**2 + sp.sqrt(2) * s + sp.exp(-1), True),
    ((s + sp.pi) ** 3, True),
    ((s + 1) * (s + sp.sqrt(2) * sp.Rational(1, 10**10)), True),  # slow but stable
    (s**2 - sp.sqrt(2) * s + 1, False),
    ((s + sp.sqrt(3)) * (s - sp.exp(-1)), False),
    # roots exactly on the imaginary axis: double-precision roots put them at
    # Re s = +-1e-16 and cannot decide; the answer must be False
    ((s + 1) * (s**2 + sp.exp(-1)), False),
    ((s + 1) * (s**2 + sp.sqrt(2)), False),
    ((s + 2) * (s**2 + sp.sqrt(3)) * (s + sp.sqrt(2)), False),
    ((s**2 + sp.sqrt(2)) ** 2 * (s + 1), False),
    ((s**2 + sp.pi) * (s**2 + 2 * s + sp.E), False),
    # the zero pivot is sqrt(2) sqrt(3) - sqrt(6), pi e - e pi: not exactly 0 once rounded
    ((s + sp.sqrt(2)) * (s**2 + sp.sqrt(3)), False),
    ((s + sp.E) * (s**2 + sp.pi), False),
    ((s + sp.pi) * (s**2 + sp.exp(-1)) * (s + 1), False),
    # here the rounded zero pivot is ~1e-60, not 0: only the tolerance decides it
    ((s + sp.sqrt(2)) * (s + sp.E) * (s**2 + sp.sqrt(3)), False),
    ((s + sp.sqrt(2)) * (s + sp.log(2)) * (s**2 + sp.exp(-1)), False),
    ((s + sp.sqrt(2)) * (s + sp.sqrt(5) / 3) * (s**2 + sp.pi), False),
    # negative leading coefficient: same roots as the negated polynomial
    (-(s + sp.sqrt(2)) ** 2 * (s + sp.E), True),
    (-(s - sp.sqrt(2)) * (s + sp.E), False),
])
def test_is_hurwitz_irrational_coefficients(expr, expected):
    roots = [complex(r) for r in sp.Poly(sp.expand(expr), s).nroots(n=30, maxsteps=500)]
    exact_max = max(r.real for r in roots)
    if expected:
        assert exact_max < 0
    else:
        assert exact_max > -1e-20
    assert is_hurwitz(expr) is expected
    assert is_hurwitz(sp.Poly(sp.expand(expr), s)) is expected
    assert is_hurwitz(sp.Poly(sp.expand(expr), s).all_coeffs()) is expected


@pytest.mark.parametrize("coeffs, expected", [([1, 1 + sp.I], True), ([1, sp.I], False),
                                              ([1, -1 + sp.sqrt(2) * sp.I], False)])
def test_is_hurwitz_complex_coefficients(coeffs, expected):
    # single root s = -c
    assert (-complex(coeffs[1]).real < 0) == expected
    assert is_hurwitz(coeffs) is expected


@pytest.mark.parametrize("form", ["list", "tuple", "expr", "poly"])
@pytest.mark.parametrize("coeffs, expected", [([1, 3, 3, 1], True), ([1, 1, 1, 1], False),
                                              ([1, -2, 5], False), ([4, 1], True)])
def test_is_hurwitz_input_forms(form, coeffs, expected):
    expr = sum(c * s ** (len(coeffs) - 1 - i) for i, c in enumerate(coeffs))
    poly = {"list": list(coeffs), "tuple": tuple(coeffs), "expr": expr,
            "poly": sp.Poly(expr, s)}[form]
    assert is_hurwitz(poly) is expected


def test_is_hurwitz_leading_zeros_ignored():
    assert is_hurwitz([0, 0, 1, 3, 3, 1]) is True
    assert is_hurwitz([0, 1, 1, 1, 1]) is False


@pytest.mark.parametrize("poly", [
    [1, sp.Symbol("a"), 1],
    s**2 + sp.Symbol("a") * s + 1,
    sp.Poly(s**2 + sp.Symbol("b", positive=True) * s + 1, s),
])
def test_is_hurwitz_symbolic_coefficients_raise(poly):
    with pytest.raises(ValueError, match="symbol"):
        is_hurwitz(poly)


@pytest.mark.parametrize("poly", [[3], [0, 0, 2], [], sp.Integer(5), sp.Poly(3, s), [0]])
def test_degree_zero_raises(poly):
    with pytest.raises(ValueError, match="degree"):
        is_hurwitz(poly)
    with pytest.raises(ValueError, match="degree"):
        routh_table(poly)
    with pytest.raises(ValueError, match="degree"):
        hurwitz_determinants(poly)


# ---------------------------------------------------------------------------
# hurwitz_determinants


def test_hurwitz_determinants_third_order_symbolic():
    a0, a1, a2, a3 = sp.symbols("a0:4")
    deltas = hurwitz_determinants([a0, a1, a2, a3])
    # H = [[a1, a3, 0], [a0, a2, 0], [0, a1, a3]]
    expected = [a1, a1 * a2 - a0 * a3, a3 * (a1 * a2 - a0 * a3)]
    assert len(deltas) == 3
    for delta, exp in zip(deltas, expected, strict=True):
        assert sp.expand(delta - exp) == 0


def test_hurwitz_determinants_fourth_order_symbolic():
    a0, a1, a2, a3, a4 = sp.symbols("a0:5")
    deltas = hurwitz_determinants(a0 * s**4 + a1 * s**3 + a2 * s**2 + a3 * s + a4)
    # Δ3 = det [[a1, a3, 0], [a0, a2, a4], [0, a1, a3]] = a1 a2 a3 - a1^2 a4 - a0 a3^2
    expected = [a1, a1 * a2 - a0 * a3, a1 * a2 * a3 - a1**2 * a4 - a0 * a3**2,
                a4 * (a1 * a2 * a3 - a1**2 * a4 - a0 * a3**2)]
    for delta, exp in zip(deltas, expected, strict=True):
        assert sp.expand(delta - exp) == 0


@pytest.mark.parametrize("coeffs", random_polynomials(60, seed=7))
def test_hurwitz_determinants_criterion_vs_roots(coeffs):
    # with a positive leading coefficient: Hurwitz <=> every Δ_i > 0
    deltas = hurwitz_determinants(coeffs)
    assert len(deltas) == len(coeffs) - 1
    assert all(d > 0 for d in deltas) == bool(max_real_root(coeffs) < 0)


@pytest.mark.parametrize("a0, a1, a2, a3", [(1, 2, 3, 5), (1, 2, 3, 7), (2, 1, 1, 1),
                                            (1, 4, 1, 3)])
def test_third_order_condition(a0, a1, a2, a3):
    # positive coefficients: Hurwitz <=> a1 a2 > a0 a3
    deltas = hurwitz_determinants([a0, a1, a2, a3])
    assert deltas[1] == a1 * a2 - a0 * a3
    assert is_hurwitz([a0, a1, a2, a3]) == (a1 * a2 > a0 * a3)
    assert_allclose(float(deltas[2]), a3 * (a1 * a2 - a0 * a3))
