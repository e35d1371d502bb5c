"""Φ derived from the dynamics and the flat output: a triangular solver (§II-B).

Written by hand: no maintained library derives flat parametrisations, and a plain
``sympy.solve`` of all the equations at once returns half-angle branches that are
singular on the axes. The flat output is differentiated along the dynamics,
``y^(j) = L_j(x, u, u̇, …)`` (a derivative of an input, ``u^(k)``, is a new unknown),
and the equations ``L_j(x, u, …) - y^(j) = 0`` are solved level by level, one step at
a time, with what is already determined kept as a symbol (so its sympy assumptions
still count). The steps, tried in this order:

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

What is solved is substituted into the equations left (or kept as a symbol once it is
determined), and the equations are simplified. Where a step has two branches, both are
followed; branches whose Φ contradicts the sympy assumptions of a state or input
(``v = Symbol("v", positive=True)``) at random flat states are dropped.

Limits: y is differentiated at most :data:`MAX_ORDER` times; equations outside the
patterns above (an input through ``u³ + u``, ``sin q`` alone, …) are not solved.
"""

import itertools
import re

import numpy as np
import sympy as sp

from ..errors import ParameterError
from ..symbols import derivative_order, flat_output_derivative

MAX_ORDER = 6
"""Highest derivative of the flat output the solver differentiates to."""
_POINTS = 200
"""Random points of the numeric checks (identically zero, assumptions of a branch)."""
_SUBSCRIPTS = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
_SUPERSCRIPTS = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")
_DOTS = {1: "\u1e8f", 2: "\u00ff"}
_NAME = re.compile(r"y_(\d+)(?:\^\((\d+)\))?")


def _show_name(match):
    index, order = match.group(1).translate(_SUBSCRIPTS), int(match.group(2) or 0)
    if order == 0:
        return f"y{index}"
    if order in _DOTS:
        return f"{_DOTS[order]}{index}"
    return f"y{index}⁽{str(order).translate(_SUPERSCRIPTS)}⁾"


def _show(expression):
    """``expression`` in one line, ``y_2^(1)`` written ``ẏ₂``."""
    return _NAME.sub(_show_name, sp.sstr(expression))


def _simplify(expression):
    """sympy's simplification, multiple angles written out again (sin 2q = 2 sin q cos q):
    the patterns below look for sin q and cos q."""
    expression = sp.sympify(expression)
    if expression.is_number or expression.is_Symbol:
        return expression
    expression = sp.simplify(expression)
    return sp.expand_trig(expression) if expression.has(sp.sin, sp.cos, sp.tan) else expression


def _random_values(symbols, rng):
    values = []
    for symbol in symbols:
        if symbol.is_positive or symbol.is_nonnegative:
            values.append(rng.uniform(0.5, 2.0, _POINTS))
        elif symbol.is_negative or symbol.is_nonpositive:
            values.append(rng.uniform(-2.0, -0.5, _POINTS))
        else:
            values.append(rng.uniform(-2.0, 2.0, _POINTS))
    return values


def _evaluate(expression, seed=0):
    """``expression`` at random values of its symbols (an array, NaN where undefined)."""
    symbols = sorted(expression.free_symbols, key=lambda s: s.name)
    function = sp.lambdify(symbols, expression, "numpy")
    with np.errstate(all="ignore"):
        value = np.asarray(function(*_random_values(symbols, np.random.default_rng(seed))))
    value = np.broadcast_to(value, (_POINTS,))
    if np.iscomplexobj(value):
        value = np.where(np.abs(value.imag) > 1e-12, np.nan, value.real)
    return value.astype(float)


class _Problem:
    """The declaration: states, inputs, dynamics, flat output, parameters, checked."""

    def __init__(self, states, inputs, dynamics, flat_output, parameters):
        self.states = _symbols("states", states)
        self.inputs = _symbols("inputs", inputs)
        self.parameters = _symbols("parameters", parameters)
        self.dynamics = _expressions("dynamics", dynamics)
        self.flat_output = _expressions("flat_output", flat_output)
        n, m = len(self.states), len(self.inputs)
        if not n or not m:
            raise ParameterError("states" if not n else "inputs",
                                 "give at least one state and one input")
        if len(self.dynamics) != n:
            raise ParameterError("dynamics", f"give one expression per state ({n}), got "
                                             f"{len(self.dynamics)}")
        if len(self.flat_output) != m:
            raise ParameterError("flat_output", f"a flat output has as many components as "
                                                f"there are inputs ({m}), got "
                                                f"{len(self.flat_output)}")
        declared = self.states + self.inputs + self.parameters
        names = [s.name for s in declared]
        twice = sorted({name for name in names if names.count(name) > 1})
        if twice:
            raise ParameterError("states", f"the names {twice} are declared twice")
        for part, expressions, allowed in (
                ("dynamics", self.dynamics, set(declared)),
                ("flat_output", self.flat_output, set(self.states + self.parameters))):
            extra = set().union(*(e.free_symbols for e in expressions)) - allowed
            if extra:
                raise ParameterError(part, f"the symbols {sorted(s.name for s in extra)} are "
                                           f"not declared; add them to parameters=")
        self.derivatives = {(u, 0): u for u in self.inputs}

    def input_derivative(self, u, k):
        """The unknown ``u^(k)``."""
        if (u, k) not in self.derivatives:
            self.derivatives[(u, k)] = sp.Symbol(f"{u.name}^({k})", real=True)
        return self.derivatives[(u, k)]

    def differentiate(self, expression, order):
        """d/dt of ``expression`` (in x, u, …, u^(order-1)) along the dynamics."""
        result = sum(sp.diff(expression, x) * f
                     for x, f in zip(self.states, self.dynamics, strict=True))
        for u, k in itertools.product(self.inputs, range(order)):
            symbol = self.input_derivative(u, k)
            if expression.has(symbol):
                result += sp.diff(expression, symbol) * self.input_derivative(u, k + 1)
        return sp.expand_mul(result)


def _symbols(name, values):
    if isinstance(values, dict):
        values = tuple(values)
    try:
        symbols = tuple(values)
    except TypeError:
        raise ParameterError(name, f"give a sequence of sympy Symbols, got {values!r}") from None
    for symbol in symbols:
        if not isinstance(symbol, sp.Symbol):
            raise ParameterError(name, f"{symbol!r} is not a sympy Symbol; declare it with "
                                       f"sympy.Symbol(...)")
    return symbols


def _expressions(name, values):
    if isinstance(values, str):
        raise ParameterError(name, f"give sympy expressions, not the string {values!r}")
    try:
        return tuple(sp.sympify(v) for v in values)
    except (TypeError, sp.SympifyError):
        raise ParameterError(name, f"give a sequence of sympy expressions, got {values!r}") \
            from None


class _State:
    """One branch of the solver: equations left, what is solved, the choices made."""

    def __init__(self, problem):
        self.problem = problem
        self.level = -1
        self.lhs = list(problem.flat_output)
        self.equations = []
        self.known = {}
        """Determined unknowns, kept as symbols: {symbol: expression of y and known ones}."""
        self.substituted = {}
        """Unknowns solved in terms of other unknowns: {symbol: expression}."""
        self.choices = []

    def copy(self):
        other = _State.__new__(_State)
        other.__dict__.update(self.__dict__)
        other.lhs, other.equations = list(self.lhs), list(self.equations)
        other.known, other.substituted = dict(self.known), dict(self.substituted)
        other.choices = list(self.choices)
        return other

    @property
    def unknowns(self):
        symbols = set(self.problem.states) | set(self.problem.derivatives.values())
        return symbols - set(self.known) - set(self.substituted)

    def unknowns_of(self, expression):
        return expression.free_symbols & self.unknowns

    def done(self):
        wanted = self.problem.states + self.problem.inputs
        return all(s in self.known or (s in self.substituted
                                       and not self.unknowns_of(self.substituted[s]))
                   for s in wanted)

    def resolved(self):
        """{symbol: expression of y and the parameters} of what is determined."""
        values = {**self.known, **{s: e for s, e in self.substituted.items()
                                   if not self.unknowns_of(e)}}
        for _ in range(len(values) + 1):
            changed = {s: e.xreplace(values) for s, e in values.items()}
            if changed == values:
                break
            values = changed
        return values

    def vanishes(self, expression):
        """Whether ``expression`` is identically zero (sympy, then random points)."""
        expression = sp.sympify(expression)
        if expression == 0:
            return True
        value = _evaluate(expression.xreplace(self.resolved()))
        finite = np.isfinite(value)
        return finite.sum() >= 5 and bool(np.all(np.abs(value[finite]) < 1e-8))

    def next_level(self):
        self.level += 1
        if self.level > 0:
            self.lhs = [self.problem.differentiate(e, self.level) for e in self.lhs]
        for i, expression in enumerate(self.lhs, start=1):
            equation = _simplify(self.without_known_angles(expression.xreplace(
                self.substituted)) - flat_output_derivative(i, self.level))
            self.equations.append(equation)

    def solve(self, symbol, value):
        """Record ``symbol = value`` and substitute it into what is left."""
        value = _simplify(value)
        if self.unknowns_of(value):
            self.substituted = {s: e.xreplace({symbol: value})
                                for s, e in self.substituted.items()}
            self.substituted[symbol] = value
            self.equations = [_simplify(e.xreplace({symbol: value})) for e in self.equations]
        else:
            self.determine(symbol, value)
        self.equations = [e for e in self.equations if not self.vanishes(e)]

    def determine(self, symbol, value):
        """Record a determined unknown; sin, cos and tan of it leave the equations, sums of
        angles with it expanded (sympy writes cos(atan2(b, a)) = a/sqrt(a² + b²) …)."""
        self.known[symbol] = value
        if any(e.has(sp.sin, sp.cos, sp.tan) for e in self.equations):
            self.equations = [_simplify(self.without_known_angles(e)) for e in self.equations]

    def without_known_angles(self, expression):
        """``expression`` with sin, cos, tan of the determined unknowns written out."""
        values = {f(s): f(v) for s, v in self.known.items() for f in (sp.sin, sp.cos, sp.tan)}
        atoms = {a for a in expression.atoms(sp.sin, sp.cos, sp.tan)
                 if a.args[0].free_symbols & set(self.known)}
        return expression.xreplace({a: sp.expand_trig(a).xreplace(values) for a in atoms})

    def check_consistent(self):
        for equation in self.equations:
            if not self.unknowns_of(equation):
                raise ParameterError(
                    "flat_output", f"the derivatives of the flat output are not independent: "
                    f"{_show(equation)} = 0 at level {self.level}; this is not a flat output "
                    f"of the dynamics")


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
    derivative = _evaluate(sp.diff(expression, unknown))
    finite = derivative[np.isfinite(derivative)]
    if finite.size < _POINTS // 4 or np.abs(finite).max() > 1e-9:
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
            found = _linear(equation, unknown)
            if found is None:
                continue
            coefficient, rest = found
            if tier == 1:
                if state.unknowns_of(coefficient) or _simplify(coefficient).is_zero is not False:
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
        (m1, c1), (m2, c2) = _split(state, first), _split(state, second)
        for angle in sorted(_angles(state, m1) & _angles(state, m2), key=lambda s: s.name):
            for direction, solution in _DIRECTIONS:
                d1, d2 = direction(angle)
                if not state.vanishes(m1 * d2 - m2 * d1):
                    continue
                radius = _simplify(m1 * d1 + m2 * d2)
                if state.vanishes(radius):
                    continue
                return _polar_branches(state, (i, j), angle, radius, solution, (-c1, -c2))
    return None


def _polar_branches(state, indices, angle, radius, solution, target):
    w1, w2 = (_simplify(w) for w in target)
    norm = sp.sqrt(w1**2 + w2**2)
    sign = _simplify(radius)
    signs = (1,) if sign.is_positive else (-1,) if sign.is_negative else (1, -1)
    branches = []
    for sigma in signs:
        branch = state.copy()
        branch.equations = [e for k, e in enumerate(branch.equations) if k not in indices]
        value = solution(sigma * w1, sigma * w2)
        branch.equations.append(_simplify(radius - sigma * norm))
        branch.determine(angle, value)
        if len(signs) > 1:
            branch.choices.append((radius, sigma, f"{_show(radius)} {'>' if sigma > 0 else '<'}"
                                                  f" 0 ({angle} = {_show(value)})"))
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
                value = sp.atan(_simplify(-a / b))
            else:
                scale = _simplify(p * b - r * a)
                value = sp.atan2(_simplify(-a * scale), _simplify(b * scale))
            state.equations.pop(index)
            state.solve(angle, value)
            return [state]
    return None


def _step_eliminate(state):
    for (i, first), (j, second) in itertools.combinations(enumerate(state.equations), 2):
        common = state.unknowns_of(first) & state.unknowns_of(second)
        for unknown in sorted(common, key=lambda s: s.name):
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
            eliminated = _simplify(b2 * first - b1 * second)
            if eliminated.has(unknown):
                continue
            fewer = len(state.unknowns_of(eliminated))
            if fewer >= min(len(state.unknowns_of(first)), len(state.unknowns_of(second))):
                continue
            kept = _simplify(b1 * first + b2 * second)
            state.equations = [e for k, e in enumerate(state.equations) if k not in (i, j)]
            state.equations += [e for e in (eliminated, kept) if not state.vanishes(e)]
            return [state]
    return None


_STEPS = (
    lambda state: _step_linear(state, 1),
    _step_polar,
    _step_tan,
    _step_eliminate,
    lambda state: _step_linear(state, 5),
    lambda state: _step_linear(state, 6),
)


def _stuck(state):
    left = sorted(s.name for s in state.unknowns
                  if s in state.problem.states + state.problem.inputs)
    equations = "; ".join(f"{_show(e)} = 0" for e in state.equations) or "none"
    raise ParameterError(
        "parametrisation",
        f"cannot derive Φ: after differentiating the flat output {state.level} times "
        f"(the limit, flatnr.derivation.MAX_ORDER), {left} are not determined (equations "
        f"left: {equations}); pass parametrisation= (Φ by hand)")


def _solve(state):
    """Every complete branch from ``state``: a list of finished states."""
    while not state.done():
        state.check_consistent()
        for step in _STEPS:
            branches = step(state)
            if branches is not None:
                break
        else:
            if state.level >= MAX_ORDER:
                _stuck(state)
            state.next_level()
            continue
        if len(branches) > 1:
            return [done for branch in branches for done in _solve(branch)]
        state = branches[0]
    return [state]


def _admissible(parametrisation):
    """Whether Φ keeps the sympy sign assumptions of the states and inputs at random flat
    states (where it is finite)."""
    tests = (("is_positive", lambda v: v > 0), ("is_negative", lambda v: v < 0),
             ("is_nonnegative", lambda v: v >= 0), ("is_nonpositive", lambda v: v <= 0),
             ("is_nonzero", lambda v: v != 0))
    for symbol, expression in parametrisation.items():
        holds = [test for name, test in tests if getattr(symbol, name)]
        if not holds:
            continue
        value = _evaluate(expression, seed=1)
        value = value[np.isfinite(value)]
        if not all(np.all(test(value)) for test in holds):
            return False
    return True


def parametrisation_branches(states, inputs, dynamics, flat_output, parameters=()):
    """Every flat parametrisation Φ the solver finds, one per sign choice (§II-B).

    Parameters
    ----------
    states, inputs : sequence of sympy.Symbol
        The state x (n symbols) and the input u (m symbols).
    dynamics : sequence of sympy expressions
        ``f(x, u)``, one per state.
    flat_output : sequence of sympy expressions
        ``y = h(x)``, m expressions in the states and parameters.
    parameters : sequence of sympy.Symbol or dict, optional
        The other symbols (a FlatModel's ``{symbol: (value, unit)}`` works too).

    Returns
    -------
    list of (str, dict)
        ``(name, Φ)`` per branch that keeps the sympy assumptions of the states and
        inputs: the name states the sign choices (``"v > 0 (theta = atan2(ẏ₂, ẏ₁))"``,
        empty for a single branch without a choice); Φ maps every state and input to an
        expression of :func:`flatnr.symbols.flat_output_derivative` symbols and the
        parameters.

    Raises
    ------
    ParameterError
        For a bad declaration, or when the solver cannot derive Φ (the message names
        the unknowns left).
    """
    problem = _Problem(states, inputs, dynamics, flat_output, parameters)
    branches = []
    for state in _solve(_State(problem)):
        values = state.resolved()
        phi = {s: sp.simplify(values[s]) for s in problem.states + problem.inputs}
        if _admissible(phi):
            branches.append((", ".join(text for _, _, text in state.choices), phi))
    if not branches:
        raise ParameterError("parametrisation", "every branch of Φ contradicts the sympy "
                             "assumptions of the states or inputs; check them")
    return branches


def derive_parametrisation(states, inputs, dynamics, flat_output, parameters=()):
    """The flat parametrisation Φ, derived from the dynamics and the flat output (§II-B).

    Parameters are those of :func:`parametrisation_branches`.

    Returns
    -------
    dict
        ``{symbol: expression}`` for every state and input, in the symbols
        ``y_i^(j)`` (:func:`flatnr.symbols.flat_output_derivative`) and the parameters.

    Raises
    ------
    ParameterError
        For a bad declaration; when the solver cannot derive Φ; when the sympy
        assumptions leave more than one branch (the message names them: declare the
        sign of a symbol, or pick one from :func:`parametrisation_branches` and pass it
        as ``parametrisation=``).
    """
    branches = parametrisation_branches(states, inputs, dynamics, flat_output, parameters)
    if len(branches) == 1:
        return branches[0][1]
    names = [name for name, _ in branches]
    listed = ", ".join(names[:-1]) + " and " + names[-1]
    raise ParameterError(
        "parametrisation",
        f"{len(branches)} branches: {listed}; declare the sign of a symbol that decides it "
        f"(positive=True or negative=True), or pass parametrisation= "
        f"(flatnr.derivation.parametrisation_branches lists them)")


def orders(parametrisation):
    """``{symbol: highest j of the y^(j) its Φ uses}``: what the dynamic extension needs."""
    return {symbol: derivative_order(sp.sympify(e)) for symbol, e in parametrisation.items()}
