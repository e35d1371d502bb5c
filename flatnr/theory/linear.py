"""The NR controller on LTI plants and its α-stability analysis (§II-A, §III-A, Appendix).

Matrices may be numeric (numpy) or symbolic (sympy); ``alpha`` and ``T`` may be
numbers or the symbols of :mod:`flatnr.symbols`. Numeric input gives numpy
arrays, anything symbolic gives sympy matrices. A bad argument (bool, string, None,
complex, NaN or inf, a misshapen matrix, a symbol where a number is needed) raises
:class:`flatnr.ParameterError` naming it.
"""

import math
from functools import lru_cache

import numpy as np
import scipy.linalg
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from .. import symbols
from ..errors import ParameterError, require_count, require_number
from ..symbols import s
from .routh import hurwitz_determinants, is_hurwitz


def _is_symbolic(*values):
    return any(isinstance(v, sp.Basic | sp.MatrixBase) for v in values)


def _require_positive(name, value, fix, *, symbolic=True):
    """A finite number > 0, or (``symbolic``) a sympy expression declared positive.

    Sympy numbers (``Rational(1, 2)``) count as numbers; booleans, strings, None and
    complex numbers are refused, whatever their value.
    """
    if isinstance(value, sp.Basic):
        if not isinstance(value, sp.Expr):
            raise ParameterError(name, f"must be a number, got {value!r} ({fix})")
        if value.free_symbols:
            if not symbolic:
                raise ParameterError(name, f"must be a number here, got the expression "
                                           f"{value} ({fix}; substitute a value)")
            if value.is_positive:
                return
            raise ParameterError(name, f"the symbol must be declared positive ({fix})")
        if not (value.is_positive and value.is_finite):
            raise ParameterError(name, f"must be a finite number > 0, got {value!r} ({fix})")
        return
    require_number(name, value, fix)


def _matrix(name, M):
    """``M`` as a sympy Matrix (sympy input) or a real numpy array; ParameterError naming
    ``name`` unless it is a 2-D matrix of finite real numbers (or sympy expressions)."""
    if isinstance(M, sp.MatrixBase):
        for entry in M:
            if (not isinstance(entry, sp.Expr) or entry.has(sp.nan, sp.zoo, sp.oo, -sp.oo)
                    or entry.is_extended_real is False):
                raise ParameterError(name, f"entries must be finite real numbers or "
                                           f"expressions, got {entry!r}")
        return M
    if M is None or isinstance(M, str | bytes):
        raise ParameterError(name, f"must be a 2-D matrix (numpy array or sympy Matrix), "
                                   f"got {M!r}")
    try:
        array = np.asarray(M)
    except (TypeError, ValueError) as error:
        raise ParameterError(name, f"must be a 2-D matrix with rows of equal length, got "
                                   f"{M!r}") from error
    if array.dtype.kind == "O":
        if any(isinstance(entry, sp.Basic) for entry in array.flat):
            raise ParameterError(name, "holds sympy entries: pass a sympy Matrix")
        try:
            array = array.astype(float)
        except (TypeError, ValueError) as error:
            raise ParameterError(name, f"entries must be real numbers, got {M!r}") from error
    if array.dtype.kind not in "iuf":
        raise ParameterError(name, f"entries must be real numbers, got dtype {array.dtype} "
                                   "(booleans, complex numbers and strings are refused)")
    if array.ndim != 2:
        raise ParameterError(name, f"must be a 2-D matrix, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ParameterError(name, "entries must be finite, got NaN or inf")
    return array


def _require_order(name, value, least):
    require_count(name, value, "the chain's size", minimum=least)


def _exact(value):
    """A float as the rational it exactly is; anything else unchanged."""
    if isinstance(value, float | np.floating | sp.Float):
        return sp.Rational(float(value))
    return sp.sympify(value)


def trivial_system(m, k):
    """The trivial flat system, eq. (trivial_system_dynamics): m chains of k+1 integrators.

    State ``[y, y', …, y^(k)]`` (blocks of size m), input ``nu = y^(k+1)``, output ``y``.
    ``B`` selects the last block and ``C`` the first, so ``B = C^T`` only when k = 0
    (see the errata).
    """
    _require_order("m", m, 1)
    _require_order("k", k, 0)
    return stabilised_chain(m, [0] * (k + 1))


def stabilised_chain(m, gains):
    """The Remark's chain of §III-A: the trivial chain with last block row ``-K_i I_m``.

    ``gains = [K_1, …, K_{k+1}]``; all zero gives :func:`trivial_system`. Integer
    gains give integer matrices, which the symbolic analysis keeps exact.

    Raises
    ------
    ParameterError
        ``m`` not a whole number >= 1; ``gains`` not a sequence of shape (k+1,),
        k+1 >= 1, of finite real numbers (int or float; booleans refused).
    """
    _require_order("m", m, 1)
    fix = "give k+1 >= 1 real gains K_1 … K_{k+1}, a list or a 1-D array"
    try:
        ndim = np.ndim(gains)
    except ValueError as error:
        raise ParameterError("gains", f"must have shape (k+1,), got {gains!r} ({fix})") from error
    if gains is None or isinstance(gains, str | bytes) or ndim != 1:
        raise ParameterError("gains", f"must have shape (k+1,), got {gains!r} ({fix})")
    if any(isinstance(gain, bool | np.bool_) for gain in gains):
        raise ParameterError("gains", f"must be numbers, not booleans, got {gains!r} ({fix})")
    gains = np.asarray(gains)
    if gains.size < 1:
        raise ParameterError("gains", f"must have shape (k+1,) with k+1 >= 1, got [] ({fix})")
    if gains.dtype.kind not in "iuf" or not np.all(np.isfinite(gains)):
        raise ParameterError("gains", f"must be finite real numbers (int or float), got "
                                      f"{gains.tolist()!r} ({fix})")
    order = len(gains)
    companion = np.diag(np.ones(order - 1, dtype=gains.dtype), 1)
    companion[-1, :] = -gains
    eye = np.eye(m, dtype=int)
    A = np.kron(companion, eye)
    B = np.kron(np.eye(order, dtype=int)[:, [-1]], eye)
    C = np.kron(np.eye(order, dtype=int)[[0], :], eye)
    return A, B, C


def _state_input(A, B):
    """``(A, B)`` checked by :func:`_matrix`, with A square (n, n) and B of shape (n, m)."""
    A, B = _matrix("A", A), _matrix("B", B)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ParameterError("A", f"must be square, shape (n, n), got shape {A.shape}")
    if B.shape[0] != n or B.shape[1] < 1:
        raise ParameterError("B", f"must have shape ({n}, m), m >= 1, with {n} rows like A, "
                                  f"got shape {B.shape}")
    return A, B


def _plant(A, B, C):
    """``(A, B, C, n, m)``: the plant checked by :func:`_matrix`, C of shape (m, n)."""
    A, B = _state_input(A, B)
    C = _matrix("C", C)
    n, m = B.shape
    if C.shape != (m, n):
        raise ParameterError(
            "C", f"must have shape ({m}, {n}): as many outputs as inputs (B has {m} columns) "
            f"and as many columns as A, got shape {C.shape}"
        )
    return A, B, C, n, m


def predictor_matrices(A, B, T):
    """``(e^{AT}, ∫_0^T e^{Aτ} dτ B)``, from one exponential of ``[[A, B], [0, 0]] T``.

    The block exponential (Van Loan) needs no inverse of ``A``, so singular ``A``
    (every integrator chain) is fine.

    Raises
    ------
    ParameterError
        ``A`` not a finite real (n, n) matrix, ``B`` not (n, m); ``T`` not a finite
        number > 0 or a positive symbol.
    """
    _require_positive("T", T, "the prediction horizon must be positive")
    A, B = _state_input(A, B)
    n, m = B.shape
    if _is_symbolic(A, B, T):
        block = sp.zeros(n + m, n + m)
        block[:n, :n] = sp.Matrix(A)
        block[:n, n:] = sp.Matrix(B)
        exponential = sp.simplify((block * T).exp())
    else:
        block = np.zeros((n + m, n + m))
        block[:n, :n] = A
        block[:n, n:] = B
        exponential = scipy.linalg.expm(block * float(T))
    return exponential[:n, :n], exponential[:n, n:]


class LinearNR:
    """The NR controller of §II-A on an LTI plant ``x' = A x + B u, y = C x``.

    ``alpha`` is the speedup, ``T`` the prediction horizon. The predictor integrates
    the plant with ``u`` frozen over ``[t, t+T]``:
    ``ŷ(t+T) = C e^{AT} x + (C ∫_0^T e^{Aτ} dτ B) u``.

    Parameters
    ----------
    A, B, C : array_like or sympy.Matrix, shapes (n, n), (n, m), (m, n)
        The plant; finite real entries (or sympy expressions).
    alpha : float or sympy expression
        The speedup α > 0 [1/s] (a number, or a symbol declared positive).
    T : float or sympy expression
        The prediction horizon T > 0 [s] (a number, or a symbol declared positive).

    Raises
    ------
    ParameterError
        A bad argument, named: bool, string, None, complex, NaN or inf, a misshapen
        matrix, a symbol not declared positive; ``C`` when the gain
        G = C ∫_0^T e^{Aτ} dτ B is singular (to working precision, for numbers);
        ``T`` when e^{AT} overflows.
    """

    def __init__(self, A, B, C, alpha, T):
        _require_positive("alpha", alpha, "the speedup must be positive; the paper takes alpha > 1")
        A, B, C, _, _ = _plant(A, B, C)
        _require_positive("T", T, "the prediction horizon must be positive")
        self.A, self.B, self.C = (
            (sp.Matrix(M) for M in (A, B, C)) if _is_symbolic(A, B, C, alpha, T)
            else (np.asarray(M, dtype=float) for M in (A, B, C))
        )
        self.alpha, self.T = alpha, T
        exponential, integral = predictor_matrices(self.A, self.B, T)
        if self.symbolic:
            self.free_response = self.C * exponential
            self.input_gain = sp.simplify(self.C * integral)
            singular = self.input_gain.det() == 0
        else:
            if not (np.all(np.isfinite(exponential)) and np.all(np.isfinite(integral))):
                raise ParameterError("T", f"e^{{AT}} overflows at T = {T!r}: shorten the "
                                          "horizon T (or scale A down)")
            self.free_response = self.C @ exponential
            self.input_gain = self.C @ integral
            singular = self._numerically_singular(integral)
        if singular:
            raise ParameterError(
                "C", "C ∫_0^T e^{Aτ} dτ B is singular (to working precision for numbers): "
                "the input does not reach the output within the horizon T; choose another "
                "output C or horizon T"
            )

    def _numerically_singular(self, integral):
        """True when G = C ∫e^{Aτ}dτ B cannot be inverted in floating point.

        G is refused when its condition number exceeds 1e12, when its smallest singular
        value is below the rounding error of the product C · ∫e^{Aτ}dτ B (n u ‖|C| |∫B|‖,
        u the unit roundoff: G is then cancellation noise, whatever its condition
        number), or when its inverse overflows.
        """
        singular_values = np.linalg.svd(self.input_gain, compute_uv=False)
        smallest, largest = singular_values.min(), singular_values.max()
        rounding = (self.C.shape[1] * np.finfo(float).eps
                    * np.linalg.norm(np.abs(self.C) @ np.abs(integral), 2))
        return bool(smallest <= rounding or largest > 1e12 * smallest
                    or smallest < 1 / np.finfo(float).max)

    @property
    def symbolic(self):
        return isinstance(self.A, sp.MatrixBase)

    def _solve(self, rhs):
        if self.symbolic:
            return self.input_gain.LUsolve(rhs)
        return np.linalg.solve(self.input_gain, rhs)

    def predict(self, x, u):
        """ŷ(t+T) = C e^{AT} x + C ∫_0^T e^{Aτ} dτ B u."""
        return self.free_response @ x + self.input_gain @ u

    def u_dot(self, x, u, r_ahead, modified=False):
        """Eq. (controller): u' = α G^{-1} e, G = C ∫_0^T e^{Aτ}dτ B, e = r(t+T) - ŷ(t+T).

        ``modified=True``: §III-B's law u' = G^{-1}(α e - C e^{AT}(A x + B u)), which
        subtracts the drift ∂g/∂x·ẋ of the predictor g = C e^{AT} x + G u, so that
        ė = ṙ(t+T) - α e.
        """
        rhs = self.alpha * (r_ahead - self.predict(x, u))
        if modified:
            drift = self.A @ x + self.B @ u if not self.symbolic else self.A * x + self.B * u
            rhs = rhs - (self.free_response @ drift if not self.symbolic
                         else self.free_response * drift)
        return self._solve(rhs)

    def _controller_matrices(self, modified):
        """(K_x, K_u, K_r) with u' = K_x x + K_u u + K_r r(t+T) for the (modified) law."""
        m = self.B.shape[1]
        F, G = self.free_response, self.input_gain
        if self.symbolic:
            eye = sp.eye(m)
            K_x = -self._solve(self.alpha * F + (F * self.A if modified else 0 * F))
            K_u = -self.alpha * eye - (self._solve(F * self.B) if modified else 0 * eye)
            K_r = self.alpha * G.inv()
        else:
            eye = np.eye(m)
            K_x = -self._solve(self.alpha * F + (F @ self.A if modified else 0.0))
            K_u = -self.alpha * eye - (self._solve(F @ self.B) if modified else 0.0)
            K_r = self.alpha * np.linalg.inv(G)
        return K_x, K_u, K_r

    def augmented_matrix(self, modified=False):
        """The coefficient of ``[x; u]`` in eq. (augmented_state_evolution).

        ``modified=True``: the loop under §III-B's law (see :meth:`u_dot`); its lower
        block row is ``[-G^{-1}(α C e^{AT} + C e^{AT} A), -α I - G^{-1} C e^{AT} B]``.
        """
        K_x, K_u, _ = self._controller_matrices(modified)
        if self.symbolic:
            return sp.Matrix(sp.BlockMatrix([[self.A, self.B], [K_x, K_u]]))
        return np.block([[self.A, self.B], [K_x, K_u]])

    def closed_loop(self, modified=False):
        """The loop as python-control systems joined by ``control.interconnect``.

        Input ``r(t+T)``; outputs ``y`` and the prediction ``ŷ(t+T)``; state ``[x; u]``
        (plant, then controller), as in :meth:`augmented_matrix`. ``modified=True``:
        under §III-B's law (see :meth:`u_dot`).
        """
        import control

        if self.symbolic:
            raise ParameterError("alpha", "closed_loop needs numeric A, B, C, alpha and T")
        n, m = self.B.shape
        plant = control.ss(self.A, self.B, np.vstack([self.C, np.eye(n)]), 0,
                           inputs=[f"u[{i}]" for i in range(m)],
                           outputs=[f"y[{i}]" for i in range(m)] + [f"x[{i}]" for i in range(n)],
                           name="plant")
        K_x, K_u, K_r = self._controller_matrices(modified)
        controller = control.ss(
            K_u, np.hstack([K_x, K_r]),
            np.vstack([np.eye(m), self.input_gain]),
            np.vstack([np.zeros((m, n + m)), np.hstack([self.free_response, np.zeros((m, m))])]),
            inputs=[f"x[{i}]" for i in range(n)] + [f"r[{i}]" for i in range(m)],
            outputs=[f"u[{i}]" for i in range(m)] + [f"yhat[{i}]" for i in range(m)],
            name="nr")
        return control.interconnect(
            [plant, controller],
            inputs=[f"r[{i}]" for i in range(m)],
            outputs=[f"y[{i}]" for i in range(m)] + [f"yhat[{i}]" for i in range(m)])


def augmented_matrix(A, B, C, alpha, T):
    """The matrix of eq. (augmented_state_evolution) for the plant ``(A, B, C)``."""
    return LinearNR(A, B, C, alpha, T).augmented_matrix()


def characteristic_polynomial(A, B, C, T=symbols.T):
    """P_α(s) = det(sI - M) of the augmented matrix M, as a ``Poly`` in ``s``.

    The coefficients are polynomials in the symbol ``alpha`` (and in ``T`` when
    ``T`` is left symbolic). Sympy input (matrices, or ``T`` a symbol or an exact
    number) is analysed exactly with sympy's exponential of ``A``. With a float ``T``
    and numeric matrices, e^{AT} is computed in floating point and M, affine in α, is
    taken exactly at those numbers: the analysis is exact on the rounded loop.

    Raises
    ------
    ParameterError
        A bad matrix (see :class:`LinearNR`) or ``T`` not a number > 0 or a positive
        symbol.
    """
    _require_positive("T", T, "the prediction horizon must be positive")
    A, B, C, _, _ = _plant(A, B, C)
    if _is_symbolic(A, B, C, T):
        exact = (sp.Matrix(M).applyfunc(_exact) for M in (A, B, C))
        M = augmented_matrix(*exact, symbols.alpha, T)
    else:
        at_one, at_two = (augmented_matrix(A, B, C, a, float(T)) for a in (1.0, 2.0))
        slope = sp.Matrix(at_two - at_one).applyfunc(_exact)
        M = sp.Matrix(at_one).applyfunc(_exact) - slope + symbols.alpha * slope
    M = DomainMatrix.from_Matrix(M)
    charpoly = [M.domain.to_sympy(c) for c in M.charpoly()]
    degree = len(charpoly) - 1
    return sp.Poly(sum(sp.expand(c) * s ** (degree - i) for i, c in enumerate(charpoly)), s)


def p_alpha(m, k):
    """Eq. (Palpha), the Appendix closed form for the trivial chain, in ``s, alpha, T``."""
    _require_order("m", m, 1)
    _require_order("k", k, 0)
    alpha, T = symbols.alpha, symbols.T
    series = sum(T**i / sp.factorial(i) * s**i for i in range(k + 2))
    return (s ** (k + 2) + alpha * sp.factorial(k + 1) / T ** (k + 1) * series) ** m


def p_terms(p_alpha_poly, m):
    """``[P_0, …, P_m]``: P_i(s) is the coefficient of α^(m-i) in P_α(s) (§II-A).

    Raises
    ------
    ParameterError
        ``p_alpha_poly`` not a sympy expression or ``Poly``; ``m`` not a whole number
        >= 1 or below the degree of P_α in α.
    """
    if not isinstance(p_alpha_poly, sp.Poly | sp.Expr):
        raise ParameterError("p_alpha_poly", f"must be a sympy expression or Poly in s and "
                                             f"alpha, got {p_alpha_poly!r}")
    _require_order("m", m, 1)
    expression = sp.expand(p_alpha_poly.as_expr() if isinstance(p_alpha_poly, sp.Poly)
                           else p_alpha_poly)
    in_alpha = sp.Poly(expression, symbols.alpha)
    if in_alpha.degree() > m:
        raise ParameterError("m", f"P_alpha has degree {in_alpha.degree()} in alpha, more "
                                  f"than m = {m}")
    return [sp.Poly(in_alpha.coeff_monomial(symbols.alpha ** (m - i)), s) for i in range(m + 1)]


def q_polynomial(p_alpha_poly, m, n):
    """Q(s) = s^(-n) Σ_i P̃_i(s), P̃_i the highest-degree term of P_i (§II-A).

    Raises
    ------
    ParameterError
        ``m`` as in :func:`p_terms`; ``n`` (the plant's state dimension) not a whole
        number >= 1, or larger than the lowest degree of Σ_i P̃_i, so that s^(-n) Σ_i P̃_i
        is not a polynomial.
    """
    _require_order("n", n, 1)
    leading = [P.LT() for P in p_terms(p_alpha_poly, m) if not P.is_zero]
    total = sum(sp.Integer(c) * s ** d[0] if c.is_Integer else c * s ** d[0]
                for d, c in leading)
    lowest = min((d[0] for d in sp.Poly(total, s).monoms()), default=0)
    if n > lowest:
        raise ParameterError("n", f"must be the plant's state dimension: s^{n} does not "
                                  f"divide Σ P̃_i = {total}, whose lowest degree is {lowest}")
    return sp.Poly(sp.cancel(total / s**n), s)


def sufficient_condition(A, B, C, T):
    """Theorem (suff-conds): True when P_0 and Q are Hurwitz, so the loop is α-stable.

    ``T`` must be a number: the condition is checked exactly on P_0 and Q.

    Raises
    ------
    ParameterError
        A bad matrix (see :class:`LinearNR`); ``T`` not a finite number > 0 (a symbol
        included).
    """
    _require_positive("T", T, "the prediction horizon must be positive", symbolic=False)
    A, B, C, n, m = _plant(A, B, C)
    poly = characteristic_polynomial(A, B, C, T)
    P_0 = p_terms(poly, m)[0]
    return bool(is_hurwitz(P_0) and is_hurwitz(q_polynomial(poly, m, n)))


@lru_cache
def _alpha_T_threshold(k):
    """Exact threshold of β = α T for the chain of order k (m = 1, T = 1), or ``oo``."""
    leading = sp.Poly(sum(s**i / sp.factorial(i) for i in range(k + 2)), s)
    if not is_hurwitz(leading):
        return sp.oo   # P_0 (the α-leading part) not Hurwitz: unstable for every large α
    beta = sp.Symbol("beta", positive=True)
    poly = sp.Poly(p_alpha(1, k).subs({symbols.alpha: beta, symbols.T: 1}), s)
    conditions = [poly.LC()] + hurwitz_determinants(poly)
    critical = sorted({r for c in conditions for r in sp.Poly(c, beta).real_roots() if r > 0},
                      key=float)
    last = critical[-1] if critical else sp.Integer(0)
    beyond = poly.subs(beta, last + 1) if critical else poly.subs(beta, 1)
    if not is_hurwitz(sp.Poly(beyond, s)):
        return sp.oo
    return last


def alpha_threshold(k, T):
    """Infimum of α such that P_α of the order-k chain is Hurwitz for every larger α.

    ``math.inf`` when no such α exists (k >= 4). Hurwitz-ness depends on α T only
    (substitute s = σ/T), so the threshold is β_k / T with an exact β_k; a symbolic
    ``T`` gives the sympy expression ``β_k / T`` (``oo`` for k >= 4).

    Raises
    ------
    ParameterError
        ``k`` not a whole number >= 0; ``T`` not a finite number > 0 or a positive
        symbol.
    """
    _require_order("k", k, 0)
    _require_positive("T", T, "the prediction horizon must be positive")
    beta = _alpha_T_threshold(k)
    if _is_symbolic(T):
        return beta / T
    return math.inf if beta == sp.oo else float(beta) / float(T)
