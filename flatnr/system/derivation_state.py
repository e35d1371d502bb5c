"""The derivation's working state (:mod:`flatnr.system.derivation`): the declaration
checked, the equations ``L_j(x, u, …) - y^(j) = 0`` of each level, what is determined.

The flat output is differentiated along the dynamics, ``y^(j) = L_j(x, u, u̇, …)`` (a
derivative of an input, ``u^(k)``, is a new unknown); what is determined is kept as a
symbol (so its sympy assumptions still count), and equations are compared with zero at
random points rather than simplified to it.
"""

import re

import numpy as np
import sympy as sp

from ..errors import ParameterError
from ..symbols import chain_derivative, flat_output_derivative
from .declaration import symbol_sequence

POINTS = 200
"""Random points of the numeric checks (identically zero, assumptions of a branch)."""
CANCEL_OPERATIONS = 400
"""Size (sympy's count_ops) up to which an expression is cancelled (``sympy.cancel``
expands, so its time grows fast with the size)."""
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


def show(expression):
    """``expression`` in one line, ``y_2^(1)`` written ``ẏ₂``."""
    return _NAME.sub(_show_name, sp.sstr(expression))


def simplified(expression, circles=None):
    """A bounded canonical form: multiple angles written out (sin 2q = 2 sin q cos q, the
    patterns look for sin q and cos q), sin² q written 1 - cos² q, and the rational
    function's numerator and denominator cancelled up to a size. Never ``sympy.simplify``:
    its time is unbounded (minutes on a quadrotor, seconds even on short expressions).
    Whether an expression vanishes is decided at random points, not by its form.
    ``circles`` ({s: c}) are symbols with s² + c² = 1, s² written 1 - c² too."""
    expression = sp.sympify(expression)
    if expression.is_number or expression.is_Symbol:
        return expression
    if expression.has(sp.sin, sp.cos, sp.tan):
        expression = _pythagorean(sp.expand_trig(expression))
    expression = _on_circles(expression, circles or {})
    if sp.count_ops(expression) > CANCEL_OPERATIONS:
        return expression
    expression = sp.cancel(expression)
    return _pythagorean(sp.expand_trig(expression)) if expression.has(sp.tan) else expression


def _on_circles(expression, circles):
    """``expression`` with every even power of a symbol s of ``circles`` ({s: c}, s² + c² = 1)
    written through c."""
    even = {p for p in expression.atoms(sp.Pow)
            if p.base in circles and p.exp.is_Integer and p.exp >= 2}
    if not even:
        return expression
    return expression.xreplace({p: sp.expand((1 - circles[p.base] ** 2) ** (p.exp // 2))
                                * p.base ** (p.exp % 2) for p in even})


def _pythagorean(expression):
    """``expression`` with every even power of sin q written through cos² q = 1 - sin² q."""
    def rewrite(power):
        return sp.expand((1 - sp.cos(power.base.args[0]) ** 2) ** (power.exp // 2)) \
            * power.base ** (power.exp % 2)

    even = {p for p in expression.atoms(sp.Pow)
            if isinstance(p.base, sp.sin) and p.exp.is_Integer and p.exp >= 2}
    if not even:
        return expression
    return expression.xreplace({p: rewrite(p) for p in even})


def random_values(symbols, rng):
    values = []
    for symbol in symbols:
        if symbol.is_positive or symbol.is_nonnegative:
            values.append(rng.uniform(0.5, 2.0, POINTS))
        elif symbol.is_negative or symbol.is_nonpositive:
            values.append(rng.uniform(-2.0, -0.5, POINTS))
        else:
            values.append(rng.uniform(-2.0, 2.0, POINTS))
    return values


def evaluate(expression, seed=0):
    """``expression`` at random values of its symbols (an array, NaN where undefined)."""
    symbols = sorted(expression.free_symbols, key=lambda s: s.name)
    function = sp.lambdify(symbols, expression, "numpy")
    with np.errstate(all="ignore"):
        value = np.asarray(function(*random_values(symbols, np.random.default_rng(seed))))
    value = np.broadcast_to(value, (POINTS,))
    if np.iscomplexobj(value):
        value = np.where(np.abs(value.imag) > 1e-12, np.nan, value.real)
    return value.astype(float)


class Problem:
    """The declaration: states, inputs, dynamics, flat output, parameters, checked; the
    derivation's budget."""

    def __init__(self, states, inputs, dynamics, flat_output, parameters, budget):
        self.budget = budget
        """The :class:`~flatnr.system.derivation_progress.Budget`, checked by the steps."""
        self.states = symbol_sequence("states", states)
        self.inputs = symbol_sequence("inputs", inputs)
        self.parameters = symbol_sequence("parameters", parameters)
        self.dynamics = expression_sequence("dynamics", dynamics)
        self.flat_output = expression_sequence("flat_output", flat_output)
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
        self._outputs, self._gradients = [list(self.flat_output)], []
        self.circles = {}
        """{sin(q): cos(q)} of the symbols :meth:`circle_symbols` made."""

    def circle_symbols(self, angle):
        """The symbols ``sin(q)``, ``cos(q)`` standing for sin and cos of a determined q."""
        sine = sp.Symbol(f"sin({angle.name})", real=True)
        self.circles[sine] = sp.Symbol(f"cos({angle.name})", real=True)
        return sine, self.circles[sine]

    def input_derivative(self, u, k):
        """The unknown ``u^(k)``."""
        if (u, k) not in self.derivatives:
            self.derivatives[(u, k)] = sp.Symbol(f"{u.name}^({k})", real=True)
        return self.derivatives[(u, k)]

    def columns(self, level):
        """What ``y^(level)`` depends on: ``x, u, …, u^(level-1)``."""
        return list(self.states) + [self.input_derivative(u, k)
                                    for k in range(level) for u in self.inputs]

    def gradients(self, level):
        """``[{symbol: ∂y_i^(level)/∂symbol}]`` over :meth:`columns` (nonzero ones), kept."""
        while len(self._gradients) <= level:
            order = len(self._gradients)
            self._gradients.append([
                {c: sp.diff(e, c) for c in self.columns(order) if e.has(c)}
                for e in self.output_derivatives(order)])
        return self._gradients[level]

    def output_derivatives(self, level):
        """``y^(level)`` along the dynamics, in x, u, …, u^(level-1), kept once computed."""
        while len(self._outputs) <= level:
            order = len(self._outputs)
            rates = dict(zip(self.states, self.dynamics, strict=True))
            rates.update({self.input_derivative(u, k): self.input_derivative(u, k + 1)
                          for k in range(order) for u in self.inputs})
            self._outputs.append([
                sp.expand_mul(sp.Add(*(g * rates[c] for c, g in gradient.items())))
                for gradient in self.gradients(order - 1)])
        return self._outputs[level]


def expression_sequence(name, values):
    if isinstance(values, str):
        raise ParameterError(name, f"give sympy expressions, not the string {values!r}")
    try:
        return tuple(sp.sympify(v) for v in values)
    except (TypeError, sp.SympifyError):
        raise ParameterError(name, f"give a sequence of sympy expressions, got {values!r}") \
            from None


class State:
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
        self.from_dynamics = False

    def copy(self):
        other = State.__new__(State)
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

    def states_done(self):
        """Whether every state is determined (its Φ free of unknowns)."""
        return all(s in self.known or (s in self.substituted
                                       and not self.unknowns_of(self.substituted[s]))
                   for s in self.problem.states)

    def use_dynamics(self):
        """Once the states are determined, the equations left become rows of the dynamics
        that hold an input not yet determined, ``f_i(x, u) = d/dt Φ(x_i)`` (the derivative
        along the trivial system): the inputs are found from them, in the symbols of the
        states, rather than from the long derivatives of y. The rows are taken shortest
        Φ(x_i) first, as long as they add to the rank in the inputs left."""
        values = self.resolved()
        m = len(self.problem.inputs)
        rows = sorted(((sp.count_ops(values[x]), index, x, f.xreplace(self.substituted))
                       for index, (x, f) in enumerate(zip(self.problem.states,
                                                          self.problem.dynamics, strict=True))),
                      key=lambda row: row[:2])
        left = sorted({u for *_, f in rows for u in self.unknowns_of(f)}, key=lambda s: s.name)
        chosen, rank = [], 0
        for _, _, x, f in rows:
            if rank == len(left):
                break
            if not self.unknowns_of(f):
                continue
            jacobian = np.array([[evaluate(sp.diff(g, u).xreplace(values), seed=2)
                                  for u in left] for g in [*(c for _, c in chosen), f]])
            finite = np.all(np.isfinite(jacobian), axis=(0, 1))
            if not finite.any():
                continue
            grown = np.linalg.matrix_rank(jacobian[:, :, np.flatnonzero(finite)[0]])
            if grown > rank:
                chosen.append((x, f))
                rank = grown
        self.equations = [self.simplified(self.without_known_angles(f) - chain_derivative(
            self.simplified(values[x]), m)) for x, f in chosen]
        self.from_dynamics = True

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

    def simplified(self, expression):
        """:func:`simplified`, after a check of the budget."""
        self.problem.budget.check()
        return simplified(expression, self.problem.circles)

    def vanishes(self, expression):
        """Whether ``expression`` is identically zero (sympy, then random points)."""
        expression = sp.sympify(expression)
        if expression == 0:
            return True
        value = evaluate(expression.xreplace(self.resolved()))
        finite = np.isfinite(value)
        return finite.sum() >= 5 and bool(np.all(np.abs(value[finite]) < 1e-8))

    def next_level(self):
        self.level += 1
        self.lhs = self.problem.output_derivatives(self.level)
        for i, expression in enumerate(self.lhs, start=1):
            equation = self.simplified(self.without_known_angles(expression.xreplace(
                self.substituted)) - flat_output_derivative(i, self.level))
            self.equations.append(equation)

    def solve(self, symbol, value):
        """Record ``symbol = value`` and substitute it into what is left."""
        value = self.simplified(value)
        if self.unknowns_of(value):
            self.substituted = {s: e.xreplace({symbol: value})
                                for s, e in self.substituted.items()}
            self.substituted[symbol] = value
            self.equations = [self.simplified(e.xreplace({symbol: value})) for e in self.equations]
        else:
            self.determine(symbol, value)
        self.equations = [e for e in self.equations if not self.vanishes(e)]

    def determine(self, symbol, value):
        """Record a determined unknown; sin, cos and tan of it leave the equations, sums of
        angles with it expanded (:meth:`without_known_angles`)."""
        self.known[symbol] = value
        if any(e.has(sp.sin, sp.cos, sp.tan) for e in self.equations):
            self.equations = [self.simplified(self.without_known_angles(e)) for e in self.equations]

    def without_known_angles(self, expression):
        """``expression`` with sin, cos, tan of the determined unknowns as the symbols
        ``sin(q)``, ``cos(q)`` (:meth:`Problem.circle_symbols`, their values kept in
        :attr:`known`): an equation stays a polynomial in them instead of growing with
        the square roots that sympy writes for cos(atan2(b, a))."""
        atoms = {a for a in expression.atoms(sp.sin, sp.cos, sp.tan)
                 if a.args[0].free_symbols & set(self.known)}
        if not atoms:
            return expression
        values = {}
        for angle in set().union(*(a.args[0].free_symbols for a in atoms)) & set(self.known):
            sine, cosine = self.problem.circle_symbols(angle)
            if sine not in self.known:
                self.known[sine] = sp.expand_trig(sp.sin(self.known[angle]))
                self.known[cosine] = sp.expand_trig(sp.cos(self.known[angle]))
            values.update({sp.sin(angle): sine, sp.cos(angle): cosine,
                           sp.tan(angle): sine / cosine})
        return expression.xreplace({a: sp.expand_trig(a).xreplace(values) for a in atoms})

    def check_consistent(self):
        for equation in self.equations:
            if not self.unknowns_of(equation):
                raise ParameterError(
                    "flat_output", f"the derivatives of the flat output are not independent: "
                    f"{show(equation)} = 0 at level {self.level}; this is not a flat output "
                    f"of the dynamics")


