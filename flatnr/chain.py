"""The flat chain of a declared model: k, the dynamic extension, the split z = (x_d, u_d),
Ψ, Φ and the predictor (§III, §III-C).

Given the declaration (dynamics f, flat output h, parametrisation Φ), the trivial
chain is ``ỹ = [y, …, y^(k)]``, ``ν = y^(k+1)``, where y^(k+2) is the highest
derivative Φ of the inputs uses. Inputs whose Φ does not reach y^(k+2) are extended
(they become states); the closed-loop state z is the model state and the extended
inputs, split into x_d (Φ depends on ỹ only) and u_d (Φ depends on ν), Assumption 4.
"""

from functools import cached_property

import sympy as sp

from .cache import derived
from .errors import ParameterError
from .symbols import T, chain_derivative, derivative_order, flat_output_derivatives


class FlatChain:
    """The flat chain of ``model`` (a :class:`flatnr.FlatModel`), derived on first use.

    Every sympy expression is in the model's symbols, the ``y_i^(j)`` of
    :func:`flatnr.symbols.flat_output_derivative` and the symbol ``T``.
    """

    def __init__(self, model):
        self.model = model
        self.declaration_key = model.declaration_key

    def __repr__(self):
        return f"<FlatChain of the {self.model.name}: k = {self.k}>"

    @cached_property
    def _orders(self):
        return {symbol: derivative_order(expression)
                for symbol, expression in self.model.parametrisation.items()}

    def _order(self, symbol):
        return self._orders[symbol]

    @property
    def m(self):
        """Number of flat outputs (= number of inputs)."""
        return self.model.flat_output.rows

    @property
    def r(self):
        """Highest derivative of ``y`` that Φ of the inputs uses."""
        return max(self._order(u) for u in self.model.inputs)

    @property
    def k(self):
        """Chain order: ``ỹ = [y, …, y^(k)]``, ``ν = y^(k+1)``, k = r - 2 (§III)."""
        return self.r - 2

    @cached_property
    def extended_inputs(self):
        """Inputs whose Φ does not involve ``y^(k+2)``: they become states (dynamic extension)."""
        return tuple(u for u in self.model.inputs if self._order(u) < self.k + 2)

    @cached_property
    def recovered_inputs(self):
        """Inputs whose Φ involves ``y^(k+2)``: recovered from z and u̇_d."""
        return tuple(u for u in self.model.inputs if u not in self.extended_inputs)

    @cached_property
    def z(self):
        """Closed-loop state: model states, then extended inputs."""
        return self.model.states + self.extended_inputs

    @cached_property
    def x_d(self):
        """Components of z whose Φ depends on ỹ only (§III-C)."""
        return tuple(c for c in self.z if self._order(c) <= self.k)

    @cached_property
    def u_d(self):
        """Components of z whose Φ depends on ν (§III-C): the direct NR's input."""
        return tuple(c for c in self.z if self._order(c) == self.k + 1)

    @cached_property
    def controls(self):
        """Symbols of the applied controls u̇_d (``thetadot`` prints as θ̇)."""
        return tuple(sp.Symbol(f"{c.name}dot", real=True) for c in self.u_d)

    @derived
    def recovered(self):
        """``{input: expression in z, u̇_d}`` for the recovered inputs."""
        dynamics = dict(zip(self.model.states, self.model.dynamics, strict=True))
        equations = [dynamics[c] - dot for c, dot in zip(self.u_d, self.controls, strict=True)
                     if c in self.model.states]
        solutions = sp.solve(equations, self.recovered_inputs, dict=True)
        if len(solutions) != 1:
            raise ParameterError("dynamics", f"the inputs {self.recovered_inputs} are not "
                                             f"determined uniquely by u̇_d = {self.controls}")
        return solutions[0]

    @derived
    def vector_field(self):
        """ż = F(z, u̇_d): the dynamically extended model."""
        field = [f.subs(self.recovered) for f in self.model.dynamics]
        derivatives = dict(zip(self.u_d, self.controls, strict=True))
        return sp.Matrix(field + [derivatives[u] for u in self.extended_inputs])

    @derived
    def flag(self):
        """``[y, ẏ, …, y^(k+2)]`` along F: Lie derivatives of h (the last one needs u̇_d)."""
        allowed = set(self.z) | set(self.model.parameters)
        derivatives = [self.model.flat_output]
        for j in range(1, self.k + 3):
            derivatives.append(sp.simplify(derivatives[-1].jacobian(self.z) * self.vector_field))
            extra = derivatives[-1].free_symbols - allowed
            if j <= self.k + 1 and extra:
                raise ParameterError("parametrisation", f"y^({j}) along the dynamics needs "
                                     f"{sorted(map(str, extra))}, which are not in z = {self.z}; "
                                     f"the declaration is inconsistent")
        return derivatives

    @property
    def w(self):
        """The flat state ``w = (ỹ, ν)`` as symbols, blocks ``y, ẏ, …, y^(k+1)``."""
        return sp.Matrix(sum(flat_output_derivatives(self.m, self.k + 1), []))

    @property
    def nu(self):
        """The symbols of ν = y^(k+1)."""
        return flat_output_derivatives(self.m, self.k + 1)[-1]

    @property
    def psi(self):
        """Ψ: z → w, ``[y(z), …, y^(k+1)(z)]``."""
        return sp.Matrix.vstack(*self.flag[: self.k + 2])

    @property
    def phi(self):
        """Φ: w → z."""
        return sp.Matrix([self.model.parametrisation[c] for c in self.z])

    def in_z(self, expression):
        """``expression`` (in w) at w = Ψ(z), simplified."""
        return sp.simplify(expression.xreplace(dict(zip(self.w, self.psi, strict=True))))

    @derived
    def predictor(self):
        """g(z) = Σ_{i=0}^{k+1} T^i/i! y^(i)(z): the chain's exact ŷ(t+T) (§II-A) in z."""
        return sum((T**i / sp.factorial(i) * self.flag[i] for i in range(self.k + 2)),
                   sp.zeros(self.m, 1))

    @derived
    def dg_du(self):
        """∂g/∂u_d, the Jacobian the direct NR inverts (eq. controller)."""
        return sp.simplify(self.predictor.jacobian(self.u_d))

    @derived
    def singular_factors(self):
        """Factors of the numerator and denominator of det(∂g/∂u_d) that depend on z.

        The loop is singular where one of them vanishes (unicycle ``v``; bicycle ``v``
        and ``cos δ``).
        """
        numerator, denominator = sp.fraction(sp.factor(sp.simplify(self.dg_du.det())))
        return tuple(factor for part in (numerator, denominator)
                     for factor, _ in sp.factor_list(part)[1]
                     if factor.free_symbols & set(self.z))

    @derived
    def u_d_dot_flat(self):
        """u̇_d = ∂u_d/∂ỹ · ỹ̇ + ∂u_d/∂ν · y^(k+2), from Φ, in w and y^(k+2)."""
        u_d = sp.Matrix([self.model.parametrisation[c] for c in self.u_d])
        return sp.Matrix([chain_derivative(entry, self.m) for entry in u_d])

    @derived
    def du_dnu(self):
        """∂u_d/∂ν at w = Ψ(z) (§III-C)."""
        u_d = sp.Matrix([self.model.parametrisation[c] for c in self.u_d])
        return self.in_z(u_d.jacobian(self.nu))

    @derived
    def extra_terms(self):
        """∂u_d/∂ỹ · ỹ̇ at w = Ψ(z): the terms by which "flat" differs from "direct" (§III-C)."""
        nu_dot = flat_output_derivatives(self.m, self.k + 2)[-1]
        return self.in_z(self.u_d_dot_flat.xreplace({s: 0 for s in nu_dot}))

    def round_trip_residual(self):
        """Ψ(Φ(w)) - w, simplified: the zero vector when the declaration is consistent."""
        return sp.simplify(self.psi.xreplace(dict(zip(self.z, self.phi, strict=True))) - self.w)

    def parametrisation_residual(self):
        """d/dt Φ(x) - f(Φ(x), Φ(u)) along the trivial chain, simplified: zero when Φ is flat."""
        model = self.model
        substitution = {s: model.parametrisation[s] for s in model.states + model.inputs}
        derivatives = sp.Matrix([chain_derivative(model.parametrisation[x], self.m)
                                 for x in model.states])
        return sp.simplify(derivatives - model.dynamics.xreplace(substitution))
