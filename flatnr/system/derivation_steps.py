"""The steps of the derivation's triangular solver (:mod:`flatnr.system.derivation`).

Each step takes a :class:`~flatnr.system.derivation_state.State` and returns None when it
does not apply, else the list of branches it leads to (one state, or one per sign). They
are tried in the order of ``STEPS``:

1. an equation linear in an unknown whose coefficient sympy knows to be nonzero
   (a number, a parameter, a positive symbol): solved for it;
2. the polar pattern: two equations ``P·D(q) + (R, S) = (Y_1, Y_2)`` with ``q`` an
   unknown angle, ``D(q)`` one of ``(cos q, sin q)``, ``(-sin q, cos q)``,
   ``(cos q, -sin q)``, ``(sin q, cos q)``, ``R, S`` determined and ``P`` any expression
   (it may contain ``q`` and other unknowns): ``q = atan2(±…, ±…)`` and the pair is
   replaced by ``P = ±sqrt((Y_1 - R)² + (Y_2 - S)²)``. The sign of ``P`` is a branch;
3. the tan pattern: an equation in one unknown angle through ``φ = c·q + K`` only,
   containing ``tan φ`` or dividing by ``cos φ``, that reads ``a cos φ + b sin φ = 0``
   once its denominator is cleared: ``φ = atan(-a/b)``, the principal branch
   ``-π/2 < φ < π/2`` (a steering or hitch angle);
4. elimination: two equations linear in the same unknown ``u`` (coefficients
   ``a_1, a_2``) are replaced by ``a_2 e_1 - a_1 e_2`` (free of ``u``) and
   ``a_1 e_1 + a_2 e_2`` (``a`` divided by the coefficients' common factor), an
   invertible change wherever ``a ≠ 0``: the projection that avoids dividing by a
   coefficient that vanishes on an axis;
5. an equation linear in an unknown whose coefficient is not identically zero (it may
   vanish on a singular set, and it may contain other unknowns).
"""

import itertools

import numpy as np
import sympy as sp

from .derivation_state import POINTS, evaluate, show, simplified


def _linear(equation, unknown):
    """(coefficient, rest) when ``equation = coefficient·unknown + rest``, else None."""
    coefficient = sp.diff(equation, unknown)
    if coefficient.has(unknown):
        return None
    rest = sp.expand_mul(equation - coefficient * unknown)
    if rest.has(unknown):
        rest = _independent(rest, unknown)
        if rest is None:
            return None
    return coefficient, rest


def _independent(expression, unknown):
    """``expression`` without ``unknown`` when it does not depend on it (its derivative
    vanishes at random points: then it equals itself at unknown = 1), else None. Cheaper
    than simplifying it, which on a quadrotor took minutes."""
    derivative = evaluate(sp.diff(expression, unknown))
    finite = derivative[np.isfinite(derivative)]
    if finite.size < POINTS // 4 or np.abs(finite).max() > 1e-9:
        return None
    for value in (1, 2, sp.Rational(1, 3)):
        candidate = expression.subs(unknown, value)
        if not candidate.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
            return candidate
    return None


def _step_linear(state, tier):
    """Solve an equation linear in an unknown: tier 1 (coefficient sympy knows nonzero),
    5 (coefficient determined, not identically zero), 6 (any nonzero coefficient)."""
    best = None
    for index, equation in enumerate(state.equations):
        for unknown in sorted(state.unknowns_of(equation), key=lambda s: s.name):
            state.problem.budget.check()
            found = _linear(equation, unknown)
            if found is None:
                continue
            coefficient, rest = found
            if tier == 1:
                if state.unknowns_of(coefficient) or simplified(coefficient).is_zero is not False:
                    continue
            elif tier == 5:
                if state.unknowns_of(coefficient) or state.vanishes(coefficient):
                    continue
            elif state.vanishes(coefficient):
                continue
            value = -rest / coefficient
            rank = len(state.unknowns_of(value))
            if best is None or rank < best[0]:
                best = (rank, index, unknown, value)
    if best is None:
        return None
    _, index, unknown, value = best
    state.equations.pop(index)
    state.solve(unknown, value)
    return [state]


_DIRECTIONS = (
    (lambda q: (sp.cos(q), sp.sin(q)), lambda w1, w2: sp.atan2(w2, w1)),
    (lambda q: (-sp.sin(q), sp.cos(q)), lambda w1, w2: sp.atan2(-w1, w2)),
    (lambda q: (sp.cos(q), -sp.sin(q)), lambda w1, w2: sp.atan2(-w2, w1)),
    (lambda q: (sp.sin(q), sp.cos(q)), lambda w1, w2: sp.atan2(w1, w2)),
)
"""The directions D(q) of the polar pattern and q from σ·W = ‖W‖·D(q)."""


def _split(state, equation):
    """``equation = M + C``: the terms with unknowns and the determined rest."""
    terms = sp.Add.make_args(sp.expand_mul(equation))
    rest = sp.Add(*[t for t in terms if not state.unknowns_of(t)])
    return sp.expand_mul(equation) - rest, rest


def _angles(state, expression):
    return {a.args[0] for a in expression.atoms(sp.sin, sp.cos)
            if a.args[0] in state.unknowns}


def _step_polar(state):
    for (i, first), (j, second) in itertools.combinations(enumerate(state.equations), 2):
        state.problem.budget.check()
        (m1, c1), (m2, c2) = _split(state, first), _split(state, second)
        for angle in sorted(_angles(state, m1) & _angles(state, m2), key=lambda s: s.name):
            for direction, solution in _DIRECTIONS:
                d1, d2 = direction(angle)
                if not state.vanishes(m1 * d2 - m2 * d1):
                    continue
                radius = simplified(m1 * d1 + m2 * d2)
                if state.vanishes(radius):
                    continue
                return _polar_branches(state, (i, j), angle, radius, solution, (-c1, -c2))
    return None


def _polar_branches(state, indices, angle, radius, solution, target):
    w1, w2 = (simplified(w) for w in target)
    norm = sp.sqrt(w1**2 + w2**2)
    sign = simplified(radius)
    signs = (1,) if sign.is_positive else (-1,) if sign.is_negative else (1, -1)
    branches = []
    for sigma in signs:
        branch = state.copy()
        branch.equations = [e for k, e in enumerate(branch.equations) if k not in indices]
        value = solution(sigma * w1, sigma * w2)
        branch.equations.append(simplified(radius - sigma * norm))
        branch.determine(angle, value)
        if len(signs) > 1:
            branch.choices.append((radius, sigma, f"{show(radius)} {'>' if sigma > 0 else '<'}"
                                                  f" 0 ({angle} = {show(value)})"))
        branch.equations = [e for e in branch.equations if not branch.vanishes(e)]
        branches.append(branch)
    return branches


def _homogenised(polynomial, cosine, sine):
    """``polynomial`` in (cos q, sin q) made homogeneous with cos² q + sin² q = 1 (None
    when its degrees do not share a parity)."""
    try:
        poly = sp.Poly(polynomial, cosine, sine)
    except sp.PolynomialError:
        return None
    degree = poly.total_degree()
    terms = []
    for (i, j), coefficient in poly.terms():
        if (degree - i - j) % 2:
            return None
        terms.append(coefficient * cosine**i * sine**j
                     * (cosine**2 + sine**2) ** ((degree - i - j) // 2))
    return sp.Add(*terms)


def _linear_form(expression, cosine, sine, state):
    """(a, b) when ``expression = a cos q + b sin q`` with a, b determined, else None."""
    try:
        poly = sp.Poly(expression, cosine, sine)
    except sp.PolynomialError:
        return None
    if any(sum(monomial) != 1 for monomial in poly.monoms()):
        return None
    a, b = poly.coeff_monomial(cosine), poly.coeff_monomial(sine)
    if state.unknowns_of(a) or state.unknowns_of(b):
        return None
    return a, b


def _step_tan(state):
    """An equation in one unknown angle q that reads (a cos q + b sin q) / (p cos q + r sin q)
    = 0 once made homogeneous: q on the branch where the denominator is positive (for
    ``tan q = Y``, the principal branch -π/2 < q < π/2)."""
    cosine, sine = sp.Dummy("c"), sp.Dummy("s")
    for index, equation in enumerate(state.equations):
        state.problem.budget.check()
        unknowns = state.unknowns_of(equation)
        if len(unknowns) != 1:
            continue
        (angle,) = unknowns
        rational = sp.together(equation.replace(sp.tan, lambda q: sp.sin(q) / sp.cos(q)))
        rational = rational.xreplace({sp.cos(angle): cosine, sp.sin(angle): sine})
        if rational.has(angle):
            continue
        numerator, denominator = (_homogenised(sp.expand(part), cosine, sine)
                                  for part in sp.fraction(rational))
        if numerator is None or denominator is None:
            continue
        numerator, denominator = sp.fraction(sp.factor(numerator / denominator))
        found = _linear_form(sp.expand(numerator), cosine, sine, state)
        if found is None:
            continue
        a, b = found
        for factor in sp.Mul.make_args(denominator):
            base, power = factor.as_base_exp()
            divisor = _linear_form(sp.expand(base), cosine, sine, state)
            if divisor is None or not (power.is_integer and power.is_odd):
                continue
            p, r = divisor
            if state.vanishes(p * b - r * a):
                continue
            if r == 0 and p.is_positive:
                value = sp.atan(simplified(-a / b))
            else:
                scale = simplified(p * b - r * a)
                value = sp.atan2(simplified(-a * scale), simplified(b * scale))
            state.equations.pop(index)
            state.solve(angle, value)
            return [state]
    return None


def _without(state, expression, unknown):
    """``expression`` written without ``unknown`` when it does not depend on it (its
    coefficient vanishes at random points), else None."""
    if not expression.has(unknown):
        return expression
    found = _linear(expression, unknown)
    if found is None or not state.vanishes(found[0]):
        return None
    return found[1]


def _step_eliminate(state):
    for (i, first), (j, second) in itertools.combinations(enumerate(state.equations), 2):
        common = state.unknowns_of(first) & state.unknowns_of(second)
        for unknown in sorted(common, key=lambda s: s.name):
            state.problem.budget.check()
            found1, found2 = _linear(first, unknown), _linear(second, unknown)
            if found1 is None or found2 is None:
                continue
            a1, a2 = found1[0], found2[0]
            if state.vanishes(a1) or state.vanishes(a2):
                continue
            try:
                factor = sp.gcd(sp.together(a1), sp.together(a2))
            except (sp.PolynomialError, sp.GeneratorsError, sp.CoercionFailed):
                factor = 1
            b1, b2 = sp.cancel(a1 / factor), sp.cancel(a2 / factor)
            eliminated = _without(state, simplified(b2 * first - b1 * second), unknown)
            if eliminated is None:
                continue
            fewer = len(state.unknowns_of(eliminated))
            if fewer >= min(len(state.unknowns_of(first)), len(state.unknowns_of(second))):
                continue
            kept = simplified(b1 * first + b2 * second)
            state.equations = [e for k, e in enumerate(state.equations) if k not in (i, j)]
            state.equations += [e for e in (eliminated, kept) if not state.vanishes(e)]
            return [state]
    return None


STEPS = (
    lambda state: _step_linear(state, 1),
    _step_polar,
    _step_tan,
    _step_eliminate,
    lambda state: _step_linear(state, 5),
    lambda state: _step_linear(state, 6),
)

