"""Hurwitz tests: the Routh table (exact) and the Hurwitz determinants (symbolic).

A bad polynomial (not a polynomial, coefficients NaN, inf, boolean or None, degree 0)
raises :class:`flatnr.ParameterError` naming ``poly``.
"""

import cmath
import math

import mpmath
import numpy as np
import sympy as sp

from ..errors import ParameterError
from ..symbols import s

_FORMS = ("a sympy expression in s, a sympy Poly in one variable, or a sequence of "
          "coefficients, highest degree first")


def _coefficient(c):
    """One coefficient as a sympy number or expression (a float as the rational it is).

    Raises ParameterError("poly") for booleans, None, strings, NaN, inf and anything
    that is neither a number nor a sympy expression.
    """
    if isinstance(c, bool | np.bool_):
        raise ParameterError("poly", f"coefficients must be numbers, not booleans, got {c!r}")
    if isinstance(c, int | np.integer):
        return sp.Integer(int(c))
    if isinstance(c, float | np.floating):
        if not math.isfinite(c):
            raise ParameterError("poly", f"coefficients must be finite, got {c!r}")
        return sp.Rational(*float(c).as_integer_ratio())
    if isinstance(c, complex | np.complexfloating):
        if not cmath.isfinite(c):
            raise ParameterError("poly", f"coefficients must be finite, got {c!r}")
        return sp.sympify(complex(c))
    if isinstance(c, sp.Expr):
        if c.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
            raise ParameterError("poly", f"coefficients must be finite, got {c}")
        return c
    raise ParameterError("poly", f"coefficients must be numbers or sympy expressions, got "
                                 f"{c!r} ({_FORMS})")


def coefficients(poly):
    """Coefficients of ``poly``, highest degree first, as sympy numbers or expressions.

    Parameters
    ----------
    poly : sympy expression, sympy.Poly or sequence
        A polynomial in ``s``, a ``Poly`` in one variable or a sequence (list, tuple,
        1-D array) of coefficients, highest degree first; finite numbers or sympy
        expressions, of degree >= 1 once leading zeros are dropped.

    Raises
    ------
    ParameterError
        ``poly`` of none of these forms, a coefficient that is a boolean, None, a
        string, NaN or inf, or degree 0.
    """
    if isinstance(poly, sp.Poly | sp.Expr):
        try:
            coeffs = (poly if isinstance(poly, sp.Poly)
                      else sp.Poly(sp.expand(poly), s)).all_coeffs()
        except sp.PolynomialError as error:
            raise ParameterError("poly", f"must be a polynomial in one variable, got {poly} "
                                         f"({_FORMS})") from error
    elif isinstance(poly, list | tuple) or isinstance(poly, np.ndarray) and poly.ndim == 1:
        coeffs = list(poly)
    else:
        shape = f" of shape {poly.shape}" if isinstance(poly, np.ndarray) else ""
        raise ParameterError("poly", f"must be {_FORMS}, got {poly!r}{shape}")
    coeffs = [_coefficient(c) for c in coeffs]
    while coeffs and coeffs[0] == 0:
        coeffs = coeffs[1:]
    if len(coeffs) < 2:
        raise ParameterError("poly", "needs degree >= 1 (a constant has no roots to place)")
    return coeffs


def _exact(coeffs):
    """The coefficients as sympy Rationals, or None when one is not rational."""
    exact = []
    for c in coeffs:
        if isinstance(c, sp.Float):
            exact.append(sp.Rational(c))
        elif isinstance(c, sp.Basic) and c.is_Rational:
            exact.append(c)
        else:
            return None
    return exact


def routh_table(poly):
    """Rows of the Routh table of ``poly`` (exact, rational coefficients).

    The table stops at the first zero pivot: the row that starts with zero is the
    last one returned (a zero in the first column means a root with Re s >= 0).
    """
    coeffs = _exact(coefficients(poly))
    if coeffs is None:
        raise ParameterError("poly", "routh_table needs rational coefficients")
    n = len(coeffs) - 1
    width = n // 2 + 1
    rows = [coeffs[0::2] + [sp.Integer(0)] * (width - len(coeffs[0::2])),
            coeffs[1::2] + [sp.Integer(0)] * (width - len(coeffs[1::2]))]
    while len(rows) < n + 1 and rows[-1][0] != 0:
        upper, lower = rows[-2], rows[-1]
        row = [(lower[0] * upper[j + 1] - upper[0] * lower[j + 1]) / lower[0]
               for j in range(width - 1)] + [sp.Integer(0)]
        rows.append(row)
    return rows


def hurwitz_determinants(poly):
    """Leading principal minors Δ_1 … Δ_n of the Hurwitz matrix of ``poly``.

    Works for symbolic coefficients; with a positive leading coefficient, ``poly``
    is Hurwitz if and only if every Δ_i is positive.
    """
    coeffs = coefficients(poly)
    n = len(coeffs) - 1

    def a(i):
        return coeffs[i] if 0 <= i <= n else sp.Integer(0)

    hurwitz = sp.Matrix(n, n, lambda i, j: a(2 * j - i + 1))
    return [sp.expand(hurwitz[:i, :i].det()) for i in range(1, n + 1)]


def _is_hurwitz_numeric(coeffs, digits=60):
    """Routh test in ``digits``-digit arithmetic for symbol-free, non-rational coefficients.

    A pivot below ``10**(-digits/2)`` relative to its rows counts as zero (a root on,
    or numerically indistinguishable from, the imaginary axis), so roots on the axis
    such as those of ``(s + 1)(s**2 + exp(-1))`` are not taken for stable ones, as
    double-precision ``numpy.roots`` would (real parts of ±1e-16). Complex
    coefficients fall back to the roots.
    """
    values = [sp.N(c, digits) for c in coeffs]
    if any(not v.is_real for v in values):
        roots = np.roots([complex(v) for v in values])
        return bool(np.all(roots.real < 0))
    tolerance = mpmath.mpf(10) ** (-(digits // 2))
    with mpmath.workdps(digits):
        values = [mpmath.mpf(v) for v in values]
        n = len(values) - 1
        width = n // 2 + 1
        upper = values[0::2] + [mpmath.mpf(0)] * (width - len(values[0::2]))
        lower = values[1::2] + [mpmath.mpf(0)] * (width - len(values[1::2]))
        first = [upper[0]]
        for _ in range(n):
            scale = max(abs(x) for x in upper + lower)
            if abs(lower[0]) <= tolerance * scale:
                return False
            first.append(lower[0])
            upper, lower = lower, [(lower[0] * upper[j + 1] - upper[0] * lower[j + 1]) / lower[0]
                                   for j in range(width - 1)] + [mpmath.mpf(0)]
    return all(c > 0 for c in first) or all(c < 0 for c in first)


def is_hurwitz(poly):
    """True when every root of ``poly`` lies in the open left half-plane.

    Exact (Routh table in rationals) for rational or float coefficients (a float is
    an exact binary rational); for other symbol-free coefficients such as ``exp(-1)``
    or ``sqrt(2)``, a Routh table in 60-digit arithmetic (see ``_is_hurwitz_numeric``).
    """
    if isinstance(poly, sp.Expr) and poly.free_symbols - {s}:
        raise ParameterError("poly", f"must be a polynomial in flatnr.s, got {poly}, whose "
                                     f"symbols {sorted(map(str, poly.free_symbols - {s}))} "
                                     f"are not s; substitute numbers for them")
    coeffs = coefficients(poly)
    if any(isinstance(c, sp.Basic) and c.free_symbols for c in coeffs):
        raise ParameterError("poly", "coefficients contain symbols; substitute numbers first")
    exact = _exact(coeffs)
    if exact is None:
        return _is_hurwitz_numeric(coeffs)
    rows = routh_table(exact)
    first = [row[0] for row in rows]
    if len(rows) < len(exact) or any(c == 0 for c in first):
        return False
    return all(c > 0 for c in first) or all(c < 0 for c in first)
