"""The NR controller on LTI plants and its α-stability analysis (§II-A, §III-A, Appendix).

Matrices may be numeric (numpy) or symbolic (sympy); ``alpha`` and ``T`` may be
numbers or the symbols of :mod:`flatnr.symbols`. Numeric input gives numpy
arrays, anything symbolic gives sympy matrices.
"""

import math
from functools import lru_cache

import numpy as np
import scipy.linalg
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from . import symbols
from .errors import ParameterError, require_count, require_number
from .routh import hurwitz_determinants, is_hurwitz
from .symbols import s


def _is_symbolic(*values):
    return any(isinstance(v, sp.Basic | sp.MatrixBase) for v in values)


def _require_positive(name, value, fix):
    if isinstance(value, sp.Basic) and value.free_symbols:
        if value.is_positive:
            return
        raise ParameterError(name, f"the symbol must be declared positive ({fix})")
    if isinstance(value, sp.Basic):
        if not (value.is_positive and value.is_finite):
            raise ParameterError(name, f"must be a finite number > 0, got {value!r} ({fix})")
        return
    require_number(name, value, fix)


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
    """
    _require_order("m", m, 1)
    if len(gains) < 1:
        raise ParameterError("gains", "give k+1 >= 1 gains K_1 … K_{k+1}")
    order = len(gains)
    gains = np.asarray(gains)
    companion = np.diag(np.ones(order - 1, dtype=gains.dtype), 1)
    companion[-1, :] = -gains
    eye = np.eye(m, dtype=int)
    A = np.kron(companion, eye)
    B = np.kron(np.eye(order, dtype=int)[:, [-1]], eye)
    C = np.kron(np.eye(order, dtype=int)[[0], :], eye)
    return A, B, C


def _check_shapes(A, B, C):
    A, B, C = (np.asarray(M) if not _is_symbolic(M) else M for M in (A, B, C))
    for name, M in (("A", A), ("B", B), ("C", C)):
        if len(M.shape) != 2:
            raise ParameterError(name, f"must be a 2-D matrix, got shape {M.shape}")
    n = A.shape[0]
    if A.shape != (n, n):
        raise ParameterError("A", f"must be square, got shape {A.shape}")
    if B.shape[0] != n:
        raise ParameterError("B", f"must have {n} rows like A, got shape {B.shape}")
    m = B.shape[1]
    if C.shape != (m, n):
        raise ParameterError(
            "C", f"must have shape ({m}, {n}): as many outputs as inputs (B has {m} columns) "
            f"and as many columns as A, got shape {C.shape}"
        )
    return n, m


def predictor_matrices(A, B, T):
    """``(e^{AT}, ∫_0^T e^{Aτ} dτ B)``, from one exponential of ``[[A, B], [0, 0]] T``.

    The block exponential (Van Loan) needs no inverse of ``A``, so singular ``A``
    (every integrator chain) is fine.
    """
    _require_positive("T", T, "the prediction horizon must be positive")
    if not _is_symbolic(A, B, T):
        A, B = np.asarray(A), np.asarray(B)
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
    """

    def __init__(self, A, B, C, alpha, T):
        _require_positive("alpha", alpha, "the speedup must be positive; the paper takes alpha > 1")
        _check_shapes(A, B, C)
        self.A, self.B, self.C = (
            (sp.Matrix(M) for M in (A, B, C)) if _is_symbolic(A, B, C, alpha, T)
            else (np.asarray(M, dtype=float) for M in (A, B, C))
        )
        self.alpha, self.T = alpha, T
        exponential, integral = predictor_matrices(self.A, self.B, T)
        self.free_response = self.C @ exponential if not self.symbolic else self.C * exponential
        self.input_gain = self.C @ integral if not self.symbolic else sp.simplify(self.C * integral)
        singular = (self.input_gain.det() == 0 if self.symbolic
                    else np.linalg.cond(self.input_gain) > 1e12)
        if singular:
            raise ParameterError(
                "C", "C ∫_0^T e^{Aτ} dτ B is singular: the input does not reach the output "
                "within the horizon T; choose another output C or horizon T"
            )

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
    """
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
    """``[P_0, …, P_m]``: P_i(s) is the coefficient of α^(m-i) in P_α(s) (§II-A)."""
    expression = sp.expand(p_alpha_poly.as_expr() if isinstance(p_alpha_poly, sp.Poly)
                           else p_alpha_poly)
    in_alpha = sp.Poly(expression, symbols.alpha)
    if in_alpha.degree() > m:
        raise ParameterError("m", f"P_alpha has degree {in_alpha.degree()} in alpha, more "
                                  f"than m = {m}")
    return [sp.Poly(in_alpha.coeff_monomial(symbols.alpha ** (m - i)), s) for i in range(m + 1)]


def q_polynomial(p_alpha_poly, m, n):
    """Q(s) = s^(-n) Σ_i P̃_i(s), P̃_i the highest-degree term of P_i (§II-A)."""
    leading = [P.LT() for P in p_terms(p_alpha_poly, m) if not P.is_zero]
    total = sum(sp.Integer(c) * s ** d[0] if c.is_Integer else c * s ** d[0]
                for d, c in leading)
    return sp.Poly(sp.cancel(total / s**n), s)


def sufficient_condition(A, B, C, T):
    """Theorem (suff-conds): True when P_0 and Q are Hurwitz, so the loop is α-stable.

    ``T`` must be a number: the condition is checked exactly on P_0 and Q.
    """
    n, m = _check_shapes(A, B, C)
    poly = characteristic_polynomial(A, B, C, T)
    P_0 = p_terms(poly, m)[0]
    return bool(is_hurwitz(P_0) and is_hurwitz(q_polynomial(poly, m, n)))


@lru_cache
def _alpha_T_threshold(k):
    """Exact threshold of β = α T for the chain of order k (m = 1, T = 1), or ``oo``."""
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
    """
    _require_order("k", k, 0)
    _require_positive("T", T, "the prediction horizon must be positive")
    beta = _alpha_T_threshold(k)
    if _is_symbolic(T):
        return beta / T
    return math.inf if beta == sp.oo else float(beta) / float(T)
