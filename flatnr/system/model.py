"""A differentially flat model, declared once in sympy, and the checks of its declaration.

A declaration gives the dynamics ``f(x, u)``, the flat output ``y = h(x)``, the flat
parametrisation Φ (every state and input as a function of ``y, ẏ, …``; §II-B) and
the parameters with their values and units. Everything else is derived from it,
on first use, by :class:`flatnr.system.chain.FlatChain` (the flat chain, Ψ, the predictor),
:class:`flatnr.system.controllers.Controllers` (the NR controllers) and
:class:`flatnr.system.numeric.NumericModel` (numeric functions).
"""

import hashlib
from functools import cached_property

import numpy as np
import sympy as sp
from sympy.core.function import AppliedUndef

from ..errors import ParameterError, require_number
from ..symbols import (
    T,
    alpha,
    chain_derivative,
    flat_output_derivatives,
    is_flat_output_derivative,
    t,
)
from . import cache
from .chain import FlatChain
from .controllers import Controllers
from .declaration import check_order_count, symbol_sequence
from .names import initial_keyword  # noqa: F401 (where it was defined before names)
from .numeric import NumericModel

CHECK_POINTS = 24
"""Random flat states at which a declaration's Φ is checked numerically."""
CHECK_TOLERANCE = 1e-6
"""Relative residual above which Φ is refused (rounding stays far below it; an
inconsistent Φ is off by O(1))."""
_RESERVED = {alpha.name, T.name, t.name, "s"}
_CHECKS = {}
"""The lambdified checks of Φ per declaration key (parameters are arguments)."""


def _rows(values, count):
    """A lambdified tuple of outputs as an array (outputs, count)."""
    return np.array([np.broadcast_to(np.asarray(value, dtype=float), (count,))
                     for value in values])


def _matrix(name, values, rows):
    if isinstance(values, str):
        raise ParameterError(name, f"give sympy expressions, not the string {values!r}")
    try:
        matrix = sp.Matrix([sp.sympify(v) for v in values])
    except (TypeError, sp.SympifyError):
        raise ParameterError(name, f"give one sympy expression per {rows}, got {values!r}") \
            from None
    return matrix


def _assumption_problem(symbol, value):
    """Why ``value`` contradicts the sympy assumptions of ``symbol`` (None when it does not)."""
    checks = (("positive", value > 0), ("negative", value < 0), ("nonnegative", value >= 0),
              ("nonpositive", value <= 0), ("nonzero", value != 0),
              ("integer", float(value).is_integer()))
    for assumption, holds in checks:
        if getattr(symbol, f"is_{assumption}") and not holds:
            return f"{symbol.name} is declared {assumption}"
    return None


def _parameter_value(symbol, value):
    number = require_number(symbol.name, value, "give a finite real value", positive=False)
    problem = _assumption_problem(symbol, number)
    if problem:
        raise ParameterError(symbol.name, f"got {value!r}, but {problem}; give a value that "
                                          f"satisfies it")
    return number


class FlatModel:
    """A differentially flat model, declared once; the rest is derived (§II-B, §III, §IV).

    Parameters
    ----------
    name : str
        The model's name (used in messages and file names).
    states, inputs : sequence of sympy.Symbol
        The state x (n symbols) and input u (m symbols).
    dynamics : sequence of sympy expressions
        ``f(x, u)``, one per state, in the states, inputs and parameters.
    flat_output : sequence of sympy expressions
        ``y = h(x)``, m expressions in the states and parameters.
    parametrisation : dict, optional
        Φ: every state and input as an expression of the symbols ``y_i^(j)``
        (:func:`flatnr.symbols.flat_output_derivative`) and the parameters. When omitted,
        it is derived from the dynamics and the flat output
        (:func:`flatnr.system.derivation.derive_parametrisation`); either way it is verified.
    parameters : dict, optional
        ``{symbol: (value, unit)}`` for every other symbol of the declaration; a
        value must satisfy the symbol's sympy assumptions (``positive=True`` …).
    derivation_seconds : float, optional
        The time budget [s] of Φ's derivation when ``parametrisation`` is omitted; by
        default the environment variable ``FLATNR_DERIVATION_SECONDS``, else 60 s. On a
        terminal a line on standard error shows its progress; when the budget is spent,
        the error says where it stopped (give Φ by hand then). A declaration whose flat
        output is not flat, or whose orders of Φ of the inputs do not sum to n, is
        refused before any equation is solved.
    output_units : sequence of str, optional
        The unit of each component of the flat output (``("m", "m")`` for a position);
        None (the default) when the model does not say. The command line prints the
        tracking error with a unit only when all components share a declared one.

    Raises
    ------
    ParameterError
        When the declaration is incomplete or inconsistent: a symbol that is neither a
        state, an input nor a parameter; a parameter given without its unit; Φ missing
        a state or input; Φ that is not a flat parametrisation of the dynamics (its
        residual d/dt Φ(x) - f(Φ(x), Φ(u)) is checked at random flat states, as is the
        round trip Ψ(Φ(w)) = w); chain orders that do not fit Assumption 4.

    Attributes
    ----------
    chain : flatnr.chain.FlatChain
        k, z = (x_d, u_d), Ψ, Φ, the predictor, the singular set.
    controllers : flatnr.controllers.Controllers
        ``controllers["flat"]`` … the NR controllers' u̇_d.
    numeric : flatnr.numeric.NumericModel
        Numeric functions at the parameter values.
    """

    def __init__(self, name, *, states, inputs, dynamics, flat_output, parametrisation=None,
                 parameters=None, derivation_seconds=None, output_units=None):
        if not isinstance(name, str) or not name.strip():
            raise ParameterError("name", f"give the model a non-empty name, got {name!r}")
        self.name = name
        self.states = symbol_sequence("states", states)
        self.inputs = symbol_sequence("inputs", inputs)
        self.dynamics = _matrix("dynamics", dynamics, "state")
        self.flat_output = _matrix("flat_output", flat_output, "input")
        self.parameters = self._checked_parameters(parameters)
        self.output_units = self._checked_units(output_units)
        self._check_symbols()
        self.parametrisation = self._checked_parametrisation(parametrisation, derivation_seconds)
        self._check_parametrisation_symbols()
        self._check_chain()
        self._check_flatness()
        self.own_controllers = {}

    # --- the checks of the declaration ---------------------------------------------

    def _checked_parameters(self, parameters):
        if parameters is None:
            return {}
        if not isinstance(parameters, dict):
            raise ParameterError("parameters", f"give a dict {{symbol: (value, unit)}}, "
                                               f"got {parameters!r}")
        checked = {}
        for symbol, entry in parameters.items():
            if not isinstance(symbol, sp.Symbol):
                raise ParameterError("parameters", f"the key {symbol!r} is not a sympy Symbol")
            if not (isinstance(entry, tuple | list) and len(entry) == 2
                    and isinstance(entry[1], str)):
                raise ParameterError(symbol.name, f"give (value, unit), e.g. ({entry!r}, "
                                                  f"\"m\"), got {entry!r}")
            checked[symbol] = (_parameter_value(symbol, entry[0]), entry[1])
        return checked

    def _checked_units(self, units):
        if units is None:
            return None
        if isinstance(units, str) or not hasattr(units, "__len__") \
                or not all(isinstance(unit, str) for unit in units):
            raise ParameterError("output_units", f"give one unit text per component of the "
                                                 f"flat output, e.g. (\"m\", \"m\"), got "
                                                 f"{units!r}")
        if len(units) != len(self.flat_output):
            raise ParameterError("output_units", f"give {len(self.flat_output)} units, one per "
                                                 f"component of the flat output, got "
                                                 f"{len(units)}")
        return tuple(units)

    def _checked_parametrisation(self, parametrisation, derivation_seconds):
        if parametrisation is None:
            return self._derived_parametrisation(derivation_seconds)
        if not isinstance(parametrisation, dict):
            raise ParameterError("parametrisation", f"give a dict {{symbol: expression}}, got "
                                                    f"{parametrisation!r}")
        missing = [s.name for s in self.states + self.inputs if s not in parametrisation]
        if missing:
            raise ParameterError("parametrisation", f"Φ must give every state and input, "
                                                    f"missing {missing}")
        return {symbol: sp.sympify(value) for symbol, value in parametrisation.items()}

    def _derived_parametrisation(self, derivation_seconds):
        """Φ derived from the dynamics and the flat output (:mod:`flatnr.system.derivation`), kept
        in the cache between processes under the declaration without Φ."""
        import pickle

        from .derivation import derive_parametrisation

        text = sp.srepr((self.states, self.inputs, self.dynamics, self.flat_output,
                         tuple(sorted(self.parameters, key=lambda s: s.name))))
        digest = hashlib.sha256((text + cache.source_version()).encode()).hexdigest()
        key = f"parametrisation:{digest}"
        _, data = cache.memoize(key, lambda: pickle.dumps(derive_parametrisation(
            self.states, self.inputs, self.dynamics, self.flat_output, tuple(self.parameters),
            name=self.name, derivation_seconds=derivation_seconds)), "pickle")
        return pickle.loads(data)  # noqa: S301 (a verified entry of ours)

    def _check_symbols(self):
        n, m = len(self.states), len(self.inputs)
        declared = self.states + self.inputs + tuple(self.parameters)
        names = [s.name for s in declared]
        duplicates = sorted({name for name in names if names.count(name) > 1})
        if duplicates:
            raise ParameterError("states", f"the names {duplicates} are declared twice")
        reserved = sorted(set(names) & _RESERVED | {s for s in names if s.startswith("r_")})
        if reserved:
            raise ParameterError("states", f"the names {reserved} are flatnr's own symbols "
                                           f"(alpha, T, t, s, r_i); rename them")
        if self.dynamics.rows != n:
            raise ParameterError("dynamics", f"give one expression per state ({n}), got "
                                             f"{self.dynamics.rows}")
        if self.flat_output.rows != m:
            raise ParameterError("flat_output", f"a flat output has as many components as "
                                                f"there are inputs ({m}), got "
                                                f"{self.flat_output.rows}")
        parameters = set(self.parameters)
        where = {"dynamics": (self.dynamics, set(self.states) | set(self.inputs)),
                 "flat_output": (self.flat_output, set(self.states))}
        for part, (expressions, allowed) in where.items():
            extra = expressions.free_symbols - allowed - parameters
            if extra:
                self._unknown(part, extra, "states" if part == "flat_output" else
                              "states, inputs")

    def _check_parametrisation_symbols(self):
        parameters = set(self.parameters)
        for symbol, expression in self.parametrisation.items():
            extra = {s for s in expression.free_symbols
                     if not is_flat_output_derivative(s)} - parameters
            if extra:
                self._unknown(f"parametrisation[{symbol.name}]", extra, "y_i^(j)")

    @staticmethod
    def _unknown(part, extra, allowed):
        names = sorted(s.name for s in extra)
        raise ParameterError(part, f"the symbols {names} are neither {allowed} nor parameters; "
                                   f"declare them in parameters={{symbol: (value, unit)}}")

    def _check_chain(self):
        chain = self.chain
        orders = chain.input_orders
        if any(order < 0 for order in orders.values()) or chain.r < 2:
            raise ParameterError("parametrisation", "Φ of the inputs must use y^(2) at least "
                                 "(k = r - 2 >= 0, §III)")
        check_order_count(self.name, len(self.states), orders)
        late = [x.name for x, order in chain.state_orders.items() if order > chain.k + 1]
        if late:
            raise ParameterError("parametrisation", f"Φ of the states {late} uses "
                                 f"y^({chain.k + 2}) = ν̇: Assumption 1 of §III-C "
                                 f"(Φ = Φ(ỹ, ν)) fails with k = {chain.k}")

    def _check_flatness(self):
        key = f"check:{self.numeric_key}:{CHECK_POINTS}:{CHECK_TOLERANCE}"
        try:
            cache.memoize(key, lambda: self._verify_parametrisation() or b"consistent", "check")
        except ArithmeticError as error:
            raise ParameterError("parametrisation", f"Φ cannot be evaluated at random flat "
                                 f"states with these parameter values ({error}); check their "
                                 f"size") from None

    def _checks(self):
        """Lambdified checks of Φ with the parameters as arguments, once per declaration."""
        if self.declaration_key not in _CHECKS:
            chain, m = self.chain, self.chain.m
            order = max(chain._order(s) for s in self.states + self.inputs)
            top = sum(flat_output_derivatives(m, order + 1), [])
            parameters = sorted(self.parameters, key=lambda s: s.name)
            substitution = {s: self.parametrisation[s] for s in self.states + self.inputs}
            flow = self.dynamics.xreplace(substitution)
            residual = sp.Matrix([chain_derivative(self.parametrisation[x], m)
                                  for x in self.states]) - flow
            phi = sp.Matrix([*chain.phi, sp.Mul(*chain.singular_factors).xreplace(
                dict(zip(chain.z, chain.phi, strict=True)))])

            def function(arguments, expressions):
                return sp.lambdify([*arguments, *parameters], tuple(expressions), "numpy",
                                   cse=True)

            _CHECKS[self.declaration_key] = (
                top, parameters, function(top, residual), function(top, flow.applyfunc(sp.Abs)),
                function(list(chain.w), phi), function(list(chain.z), chain.psi))
        return _CHECKS[self.declaration_key]

    def random_flat_states(self, count, *, seed=0, scale=2.0):
        """``count`` random flat states w, uniform in ±``scale``, at which Φ is finite and
        off the singular set of ∂g/∂u_d.

        Returns
        -------
        numpy.ndarray, shape (m(k+2), count)

        Raises
        ------
        ParameterError
            When fewer than one in a hundred draws is usable (Φ's domain is tiny).
        """
        _, parameters, _, _, phi, _ = self._checks()
        values = [self.parameter_values[p] for p in parameters]
        rng = np.random.default_rng(seed)
        w = rng.uniform(-scale, scale, (len(self.chain.w), 100 * count))
        with np.errstate(all="ignore"):
            z = _rows(phi(*w, *values), w.shape[1])
        good = np.flatnonzero(np.all(np.isfinite(z), axis=0) & (np.abs(z[-1]) > 1e-9))
        if good.size < count:
            raise ParameterError("count", f"only {good.size} of {w.shape[1]} random flat states "
                                          f"are inside Φ's domain; ask for fewer")
        return w[:, good[:count]]

    def random_states(self, count, *, seed=0, scale=2.0):
        """``count`` random closed-loop states z = Φ(w) (columns, shape (len(z), count)) at
        the flat states of :meth:`random_flat_states`: inside Φ's branch, off the singular
        set. The columns can be passed on to ``model.numeric`` functions."""
        return self.numeric.phi(self.random_flat_states(count, seed=seed, scale=scale))

    def _verify_parametrisation(self):
        top, parameters, residual, flow, phi, psi = self._checks()
        values = [self.parameter_values[p] for p in parameters]
        points = np.random.default_rng(0).uniform(-2.0, 2.0, (len(top), 8 * CHECK_POINTS))
        with np.errstate(all="ignore"):
            errors = np.abs(_rows(residual(*points, *values), points.shape[1]))
            sizes = _rows(flow(*points, *values), points.shape[1])
        finite = np.all(np.isfinite(errors), axis=0) & np.all(np.isfinite(sizes), axis=0)
        if finite.sum() < CHECK_POINTS:
            raise ParameterError("parametrisation", "Φ is not finite at enough random flat "
                                 "states to check it; check its domain")
        errors, sizes = errors[:, finite], sizes[:, finite]
        relative = errors / (1.0 + sizes)
        row, column = np.unravel_index(np.argmax(relative), relative.shape)
        if relative[row, column] > CHECK_TOLERANCE:
            raise ParameterError(
                "parametrisation",
                f"Φ is not a flat parametrisation of the dynamics: d/dt Φ({self.states[row]}) "
                f"- f_{row + 1}(Φ) = {errors[row, column]:.3g} at a random flat state (it must "
                f"be 0); check Φ of {self.states[row]} and of the states and inputs in "
                f"f_{row + 1}")
        try:
            w = self.random_flat_states(CHECK_POINTS)
        except ParameterError:
            raise ParameterError("parametrisation", "Φ is singular or not finite at most random "
                                 "flat states; check its domain and the parameter values") from None
        with np.errstate(all="ignore"):
            z = _rows(phi(*w, *values), w.shape[1])[:-1]
            round_trip = _rows(psi(*z, *values), w.shape[1]) - w
        worst = np.unravel_index(np.argmax(np.abs(round_trip)), round_trip.shape)
        if not abs(round_trip[worst]) <= CHECK_TOLERANCE * (1 + abs(w[worst])):
            raise ParameterError(
                "parametrisation",
                f"Ψ(Φ(w)) ≠ w: component {self.chain.w[worst[0]]} is off by "
                f"{round_trip[worst]:.3g} at a random flat state; Φ must invert Ψ (the flat "
                f"output and its derivatives along the dynamics)")
        return None

    # --- identity, copies -----------------------------------------------------------

    def __repr__(self):
        return f"<FlatModel {self.name}: z = {[s.name for s in self.chain.z]}, k = {self.chain.k}>"

    @cached_property
    def declaration_key(self):
        """SHA-256 of the declaration (without parameter values) and flatnr's source."""
        text = sp.srepr((sp.Symbol(self.name), self.states, self.inputs, self.dynamics,
                         self.flat_output,
                         tuple(sorted(self.parametrisation.items(), key=lambda i: i[0].name)),
                         tuple(sorted(self.parameters, key=lambda s: s.name))))
        return hashlib.sha256((text + cache.source_version()).encode()).hexdigest()

    @property
    def parameter_values(self):
        """``{symbol: value}`` of the parameters."""
        return {symbol: value for symbol, (value, _) in self.parameters.items()}

    @property
    def numeric_key(self):
        """:attr:`declaration_key` with the parameter values: what generated code depends on."""
        values = ",".join(f"{s.name}={v!r}" for s, v in sorted(self.parameter_values.items(),
                                                               key=lambda i: i[0].name))
        return f"{self.declaration_key}[{values}]"

    @property
    def error_unit(self):
        """The unit of the tracking error ‖r - y‖: the one of ``output_units`` when
        every component of the flat output declares it, else None (unitless or mixed)."""
        units = set(self.output_units or ())
        return units.pop() if len(units) == 1 else None

    def with_parameters(self, **values):
        """A copy of the model with other parameter values, by symbol name (e.g. ``l=3.0``).

        Raises
        ------
        ParameterError
            For a name that is not a parameter, or a value that is not finite or contradicts
            the parameter's sympy assumptions (the wheelbase ``l`` is positive).
        """
        names = {symbol.name: symbol for symbol in self.parameters}
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise ParameterError(unknown[0], f"not a parameter of the {self.name}; use "
                                             f"{sorted(names) or 'none: it has no parameters'}")
        parameters = dict(self.parameters)
        for name, value in values.items():
            parameters[names[name]] = (_parameter_value(names[name], value),
                                       parameters[names[name]][1])
        try:
            copy = FlatModel(self.name, states=self.states, inputs=self.inputs,
                             dynamics=self.dynamics, flat_output=self.flat_output,
                             parametrisation=self.parametrisation, parameters=parameters,
                             output_units=self.output_units)
            copy.own_controllers = dict(self.own_controllers)
            return copy
        except ParameterError as error:
            changed = ", ".join(f"{name} = {value!r}" for name, value in values.items())
            raise ParameterError(", ".join(values), f"with {changed}: {error}") from None

    def with_controller(self, name, controls):
        """A copy of the model with one more controller, ``name``: a given law u̇_d.

        Parameters
        ----------
        name : str
            Its name (not one of :data:`flatnr.system.controllers.CONTROLLERS`).
        controls : sympy Matrix, shape (m, 1)
            u̇_d in the order of ``model.chain.controls``, an expression of z, the
            reference ahead r_i = r_i(t+T) (:func:`flatnr.symbols.reference_ahead`),
            ``alpha``, ``T`` and the parameters.

        Raises
        ------
        ParameterError
            For a taken name, a wrong shape or a symbol the loop does not have.
        """
        from ..symbols import reference_ahead
        from .controllers import CONTROLLERS

        if not isinstance(name, str) or not name or name in CONTROLLERS:
            raise ParameterError("name", f"give a new controller name, not one of "
                                         f"{', '.join(CONTROLLERS)}; got {name!r}")
        try:
            controls = sp.Matrix(controls)
        except (TypeError, ValueError, sp.SympifyError):
            raise ParameterError("controls", f"give a sympy Matrix, got {controls!r}") from None
        if controls.shape != (self.chain.m, 1):
            raise ParameterError("controls", f"give {self.chain.m} expressions (u̇_d = "
                                             f"{self.chain.controls}), got shape "
                                             f"{controls.shape}")
        allowed = (set(self.chain.z) | set(reference_ahead(self.chain.m)) | {alpha, T}
                   | set(self.parameters))
        undefined = sorted(map(str, controls.atoms(AppliedUndef)))
        if undefined or controls.has(sp.I):
            raise ParameterError("controls", f"must be real expressions of elementary "
                                             f"functions, got {undefined or 'I'}")
        extra = controls.free_symbols - allowed
        if extra:
            raise ParameterError("controls", f"the symbols {sorted(map(str, extra))} are not "
                                             f"in z, r_i, alpha, T or the parameters")
        copy = FlatModel(self.name, states=self.states, inputs=self.inputs,
                         dynamics=self.dynamics, flat_output=self.flat_output,
                         parametrisation=self.parametrisation, parameters=self.parameters,
                         output_units=self.output_units)
        copy.own_controllers = dict(self.own_controllers, **{name: controls})
        return copy

    # --- what is derived -------------------------------------------------------------

    @cached_property
    def chain(self):
        """The flat chain (§III): :class:`flatnr.system.chain.FlatChain`."""
        return FlatChain(self)

    @cached_property
    def controllers(self):
        """The NR controllers (§III, §IV): :class:`flatnr.system.controllers.Controllers`."""
        return Controllers(self)

    @cached_property
    def numeric(self):
        """Numeric functions at the parameter values:
        :class:`flatnr.system.numeric.NumericModel`."""
        return NumericModel(self)

    def flatsys(self):
        """The extended model (state z, input u̇_d) as a ``control.flatsys.FlatSystem``.

        ``forward(z, u̇_d)`` gives, per flat output, ``[y_i, …, y_i^(k+2)]``;
        ``reverse(flag)`` gives ``(z, u̇_d)`` through Φ.
        """
        from control.flatsys import FlatSystem

        chain, numeric = self.chain, self.numeric
        top = flat_output_derivatives(chain.m, chain.k + 2)[-1]
        flag = numeric.expression(sp.Matrix.vstack(*chain.flag), [*chain.z, *chain.controls])
        state = numeric.expression(sp.Matrix([*chain.phi, *chain.u_d_dot_flat]),
                                   [*chain.w, *top])
        field = numeric.field()
        n, m, depth = len(chain.z), chain.m, chain.k + 3

        def forward(x, u, params=None):
            values = flag(*x, *u).reshape(depth, m)
            return [values[:, i] for i in range(m)]

        def reverse(zflag, params=None):
            values = np.array(zflag, dtype=float).T.reshape(-1)
            result = state(*values)
            return result[:n], result[n:]

        def update(t, x, u, params=None):
            return field(*x, *u)

        return FlatSystem(forward, reverse, update, name=self.name,
                          states=[c.name for c in chain.z],
                          inputs=[c.name for c in chain.controls],
                          outputs=[f"y[{i}]" for i in range(m)])
