"""Reference signals r(t) for the flat output, with analytic time derivatives (§V)."""

from functools import cache

import numpy as np
import sympy as sp
from sympy.core.function import AppliedUndef

from ..errors import ParameterError, require_number
from ..symbols import t
from .expressions import parse_expressions


class Reference:
    """r(t) ∈ R^m and its time derivatives.

    ``derivatives(t, order)`` returns an array of shape ``(order + 1, m) + shape(t)``;
    ``position(t)`` returns r(t) as a tuple of floats for a float ``t`` (the
    per-step call of the simulator). ``start``, when given, is the paper's initial
    position paired with this reference (§V). Build one with
    :meth:`from_expressions`, :meth:`from_text` or :meth:`from_callable`.
    """

    def __init__(self, name, m, derivatives, position, *, start=None, expressions=None):
        self.name = name
        self.m = m
        self._derivatives = derivatives
        self._position = position
        if start is not None:
            if isinstance(start, str) or not hasattr(start, "__len__") \
                    or (isinstance(start, np.ndarray) and start.ndim != 1):
                raise ParameterError("start", f"give the {m} coordinates of the initial flat "
                                              f"output as a sequence, got {start!r}")
            start = tuple(require_number(f"start[{i}]", c, "give finite coordinates",
                                         positive=False) for i, c in enumerate(start))
            if len(start) != m:
                raise ParameterError("start", f"give {m} coordinates, got {len(start)}")
        self.start = start
        self.expressions = expressions
        self._key = None
        self._jets = {}

    @property
    def position(self):
        """r(t) as a tuple of floats for a float ``t`` (the per-step call of the simulator)."""
        if self._position is None:
            self._position = sp.lambdify(t, tuple(self.expressions), "math")
        return self._position

    def jet(self, order):
        """r(t), ṙ(t), …, r^(order)(t) as one flat tuple of (order + 1) m floats for a float
        ``t``, ``(r_1, …, r_m, ṙ_1, …, r_m^(order))``: the per-step call of a law of the
        reference's derivatives (lambdified once per order from the expressions, math
        module; otherwise :meth:`derivatives` at that time)."""
        if order not in self._jets:
            if self.expressions is None:
                def jet(time):
                    return tuple(float(c) for c in self.derivatives(time, order).ravel())
            else:
                jet = sp.lambdify(t, tuple(self.expressions.diff(t, j)[i]
                                           for j in range(order + 1) for i in range(self.m)),
                                  "math")
            self._jets[order] = jet
        return self._jets[order]

    @property
    def key(self):
        """What generated code for this reference depends on: its sympy expressions."""
        if self.expressions is None:
            raise ParameterError("reference", "a reference from a callable has no expressions "
                                              "to generate code from")
        if self._key is None:
            self._key = sp.srepr(self.expressions)
        return self._key

    def __repr__(self):
        return f"<Reference {self.name}>"

    @classmethod
    def from_expressions(cls, expressions, *, name="reference", start=None):
        """From sympy expressions in the symbol :data:`flatnr.t`; sympy derives the derivatives.

        Each order is lambdified once, the first time it is asked for.
        """
        try:
            expressions = sp.Matrix([sp.sympify(e, strict=True) for e in expressions])
        except (TypeError, sp.SympifyError):
            raise ParameterError("expressions", f"give sympy expressions in flatnr.t, got "
                                                f"{expressions!r}") from None
        if expressions.rows == 0:
            raise ParameterError("expressions", "give at least one expression")
        expressions = expressions.xreplace({s: t for s in expressions.free_symbols
                                            if isinstance(s, sp.Symbol) and s.name == "t"})
        undefined = expressions.atoms(AppliedUndef)
        if undefined or expressions.has(sp.I):
            raise ParameterError("expressions", f"must be real expressions of elementary "
                                                f"functions of t, got "
                                                f"{sorted(map(str, undefined)) or 'I'}")
        extra = expressions.free_symbols - {t}
        if extra:
            raise ParameterError("expressions", f"may contain only the time t, found "
                                                f"{sorted(map(str, extra))}; substitute "
                                                f"numbers for them")
        compiled = {}

        def derivatives(time, order):
            for j in range(order + 1):
                if j not in compiled:
                    compiled[j] = sp.lambdify(t, tuple(expressions.diff(t, j)), "numpy")
            shape = np.shape(time)
            return np.array([[np.broadcast_to(value, shape) for value in compiled[j](time)]
                             for j in range(order + 1)], dtype=float)

        return cls(name, expressions.rows, derivatives, None, start=start,
                   expressions=expressions)

    @classmethod
    def from_text(cls, text, *, name=None, start=None):
        """From comma-separated expressions in ``t``, one per component:
        ``Reference.from_text("20*cos(t/4), 20*sin(t/4)")``.

        The text may hold numbers, ``t``, ``pi``, ``E``, ``+ - * / **`` and the elementary
        functions of :data:`flatnr.system.expressions.FUNCTIONS`, nothing else; it is
        checked before sympy reads it (:func:`~flatnr.system.expressions.parse_expressions`),
        so no other Python runs. ``name`` defaults to the text.

        Raises
        ------
        ParameterError
            Naming ``text``, for any other text.
        """
        expressions = parse_expressions(text, "text")
        try:
            return cls.from_expressions(expressions, name=text.strip() if name is None
                                        else name, start=start)
        except ParameterError as error:
            if error.parameter != "expressions":
                raise
            raise ParameterError("text", str(error).removeprefix("expressions: ")) from None

    @classmethod
    def from_callable(cls, function, m, *, name="reference", start=None):
        """From ``function(t, order)`` returning r(t) … r^(order)(t), shape (order + 1, m).

        ``t`` is a float; arrays of times are evaluated one time at a time.
        """
        if not callable(function):
            raise ParameterError("function", f"give a function f(t, order), got {function!r}")
        if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 1:
            raise ParameterError("m", f"give the number of components (>= 1), got {m!r}")
        def call(time, order):
            try:
                value = np.asarray(function(float(time), order), dtype=float)
            except (TypeError, ValueError) as error:
                raise ParameterError("function", f"f(t, order) must return numbers, shape "
                                                 f"(order + 1, {m}); calling it failed: "
                                                 f"{error}") from None
            if value.shape != (order + 1, m):
                raise ParameterError("function", f"f(t, order) must return shape (order + 1, "
                                                 f"{m}) = ({order + 1}, {m}), got {value.shape}")
            return value

        def derivatives(time, order):
            if np.ndim(time) == 0:
                return call(time, order)
            values = [call(s, order) for s in np.ravel(time)]
            return np.stack(values, axis=-1).reshape((order + 1, m) + np.shape(time))

        def position(time):
            return tuple(float(c) for c in call(time, 0)[0])

        return cls(name, m, derivatives, position, start=start)

    def derivatives(self, time, order):
        """``[r(t), ṙ(t), …, r^(order)(t)]``, shape ``(order + 1, m) + shape(t)``."""
        if not (isinstance(order, int | np.integer) and order >= 0):
            raise ParameterError("order", f"must be an integer >= 0, got {order!r}")
        return self._derivatives(time, order)

    def __call__(self, time):
        """r(t), shape ``(m,) + shape(t)``."""
        return self.derivatives(time, 0)[0]


@cache
def sine():
    """The sine of §V, r(t) = [t/5, 10 sin(2π t/50)], started from (12, -4)."""
    return Reference.from_expressions([t / 5, 10 * sp.sin(2 * sp.pi * t / 50)], name="sine",
                                      start=(12, -4))


@cache
def spiral():
    """The spiral of §V, e^{0.0125 s}[cos 0.25 s, sin 0.25 s], s = 284 - t, from (-12, -13)."""
    s = 284 - t
    growth, turn = sp.Rational(125, 10000), sp.Rational(1, 4)
    return Reference.from_expressions(
        [sp.exp(growth * s) * sp.cos(turn * s), sp.exp(growth * s) * sp.sin(turn * s)],
        name="spiral", start=(-12, -13))


def constant(point):
    """The constant reference r(t) = point (the setting of §III-B's convergence proof)."""
    if isinstance(point, str) or not hasattr(point, "__len__") or len(point) == 0:
        raise ParameterError("point", f"give the coordinates as a sequence, e.g. [1.0, 2.0], "
                                      f"got {point!r}")
    point = [require_number(f"point[{i}]", c, "give finite coordinates", positive=False)
             for i, c in enumerate(point)]
    return Reference.from_expressions([sp.Float(c) for c in point], name="constant")


REFERENCES = {"sine": sine, "spiral": spiral}


def get_reference(name):
    """``name`` itself if it is a Reference, else the paper's reference of that name.

    Raises
    ------
    ParameterError
        For anything else, naming ``reference`` and how to make one.
    """
    if isinstance(name, Reference):
        return name
    if callable(name):
        raise ParameterError("reference", "a plain function is not a Reference; wrap it with "
                                          "flatnr.Reference.from_callable(f, m), f(t, order) "
                                          "returning r(t) … r^(order)(t), shape (order + 1, m), "
                                          "or use Reference.from_expressions([...])")
    if not isinstance(name, str) or name not in REFERENCES:
        raise ParameterError("reference", f"unknown reference {name!r}; use one of "
                                          f"{sorted(REFERENCES)} or a flatnr.Reference")
    return REFERENCES[name]()
