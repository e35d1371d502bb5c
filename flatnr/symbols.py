"""The symbols of the paper: s, α, T, the time t, and the coordinates of the trivial chain.

``y_i^(j)`` is the j-th time derivative of flat output component i (§II-B, §III);
``r_i`` stands for the reference ahead, ``r_i(t+T)`` (eq. controller), and ``r_i^(j)`` for
the j-th time derivative of the reference at t (the feedforward law "flat-ff").
"""

import re

import sympy as sp

s = sp.Symbol("s")
alpha = sp.Symbol("alpha", positive=True)
T = sp.Symbol("T", positive=True)
t = sp.Symbol("t", real=True)

_DERIVATIVE_NAME = re.compile(r"y_(\d+)(?:\^\((\d+)\))?$")


def flat_output_derivative(i, j):
    """The symbol ``y_i^(j)``: the j-th time derivative of flat output component i (1-based)."""
    return sp.Symbol(f"y_{i}" if j == 0 else f"y_{i}^({j})", real=True)


def flat_output_derivatives(m, order):
    """``[[y_1^(j), …, y_m^(j)] for j = 0 … order]``: the coordinates of the trivial system."""
    return [[flat_output_derivative(i, j) for i in range(1, m + 1)] for j in range(order + 1)]


def derivative_order(expression):
    """Highest j of the symbols ``y_i^(j)`` in ``expression`` (-1 when there is none)."""
    orders = [int(match.group(2) or 0) for symbol in expression.free_symbols
              if (match := _DERIVATIVE_NAME.match(symbol.name))]
    return max(orders, default=-1)


def is_flat_output_derivative(symbol):
    """Whether ``symbol`` is one of the ``y_i^(j)``."""
    return bool(_DERIVATIVE_NAME.match(symbol.name))


def chain_derivative(expression, m):
    """d/dt of ``expression`` along the trivial system: Σ ∂/∂y_i^(j) · y_i^(j+1)."""
    order = derivative_order(expression)
    derivatives = flat_output_derivatives(m, order + 1)
    return sum(sp.diff(expression, derivatives[j][i]) * derivatives[j + 1][i]
               for j in range(order + 1) for i in range(m))


def reference_ahead(m):
    """The symbols ``r_1 … r_m`` standing for the reference ahead, ``r(t+T)``."""
    return sp.Matrix(sp.symbols(f"r_1:{m + 1}", real=True))


def reference_derivatives(m, order):
    """``[[r_1^(j), …, r_m^(j)] for j = 0 … order]``: the symbols of the reference's
    derivatives at t, r(t), ṙ(t), …, r^(order)(t) (``r_i^(0)`` is r_i(t), not the reference
    ahead ``r_i``)."""
    return [[sp.Symbol(f"r_{i}^({j})", real=True) for i in range(1, m + 1)]
            for j in range(order + 1)]


def rotation(angle, *, clockwise):
    """The planar rotation by ``angle``, clockwise or counterclockwise (§IV's R(θ))."""
    c, s_ = sp.cos(angle), sp.sin(angle)
    return sp.Matrix([[c, s_], [-s_, c]]) if clockwise else sp.Matrix([[c, -s_], [s_, c]])
