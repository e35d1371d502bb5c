"""The flat chain of a declared model: k, the dynamic extension, z, Ψ, Φ and the
predictor (§III, §III-C).

Given the declaration (dynamics f, flat output h, parametrisation Φ), let o_j be the
highest derivative of y that Φ of input u_j uses. The chain has order k = max_j o_j - 2:
ỹ = [y, …, y^(k)], ν = y^(k+1), and ν̇ = y^(k+2) is what the NR controller sets
(eq. closed-loop-controller). Input u_j is dynamically extended e_j = k + 2 - o_j times:
u_j, u̇_j, …, u_j^(e_j - 1) become states, so that every control (u_j^(e_j) of an extended
input, u_j itself otherwise) is given by Φ at order k + 2. The closed-loop state z is the
model state and these extension states.

The construction needs z ↔ w = (ỹ, ν) one to one (Assumption 4 of §III-C): z has
n + Σ e_j components and w has m(k+2), so the counts agree exactly when the orders of Φ of
the inputs sum to the number of states n. Extending every input once more adds m to both
sides: when n ≠ Σ o_j no dynamic extension of the inputs fits, whatever k (a change of
inputs, to one whose Φ has another order, may). When moreover Φ of the model state does
not depend on ν (Assumption 3), z splits into x_d (Φ depends on ỹ only) and u_d (Φ
depends on ν), and the controls are u̇_d: the paper's direct NR applies (§III-C).
"""

from functools import cached_property

import sympy as sp

from ..errors import ParameterError
from ..symbols import T, chain_derivative, derivative_order, flat_output_derivatives
from .cache import derived

_DOTS = {1: "dot", 2: "ddot", 3: "dddot"}


def derivative_symbol(symbol, order):
    """The symbol of the ``order``-th time derivative of ``symbol``: ``a`` → ``adot``,
    ``addot``, ``adddot``, then ``a_d4`` …"""
    if order == 0:
        return symbol
    return sp.Symbol(f"{symbol.name}{_DOTS.get(order, f'_d{order}')}", real=True)


def simplified(expression):
    """``sympy.simplify`` of ``expression``, or its ``sympy.fu`` trigonometric form when that
    has fewer operations (fu finds v cos θ₁ where simplify leaves a ratio of cosines)."""
    expression = sp.simplify(expression)
    return min((expression, sp.fu(expression)), key=sp.count_ops)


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
    def input_orders(self):
        """``{input: o_j}``: the highest derivative of y that Φ of each input uses."""
        return {u: derivative_order(self.model.parametrisation[u]) for u in self.model.inputs}

    @cached_property
    def state_orders(self):
        """``{state: order}``: the highest derivative of y that Φ of each state uses."""
        return {x: derivative_order(self.model.parametrisation[x]) for x in self.model.states}

    @property
    def m(self):
        """Number of flat outputs (= number of inputs)."""
        return self.model.flat_output.rows

    @property
    def r(self):
        """Highest derivative of ``y`` that Φ of the inputs uses, max_j o_j."""
        return max(self.input_orders.values())

    @property
    def k(self):
        """Chain order: ``ỹ = [y, …, y^(k)]``, ``ν = y^(k+1)``, k = r - 2 (§III)."""
        return self.r - 2

    @cached_property
    def extension_orders(self):
        """``{input: e_j}``, e_j = k + 2 - o_j: how often each input is extended."""
        return {u: self.k + 2 - o for u, o in self.input_orders.items()}

    @cached_property
    def extended_inputs(self):
        """Inputs extended at least once (they are states of z)."""
        return tuple(u for u, e in self.extension_orders.items() if e > 0)

    @cached_property
    def recovered_inputs(self):
        """Inputs that are not extended: given by Φ at order k + 2."""
        return tuple(u for u in self.model.inputs if u not in self.extended_inputs)

    @cached_property
    def extension_states(self):
        """``{symbol: (input, i)}``: the states ``u_j^(i)``, i < e_j, of the extension."""
        return {derivative_symbol(u, i): (u, i) for u, e in self.extension_orders.items()
                for i in range(e)}

    @cached_property
    def z(self):
        """Closed-loop state: model states, then the extension states."""
        return self.model.states + tuple(self.extension_states)

    @cached_property
    def _phi_of(self):
        """Φ of every component of z and of the inputs."""
        phi = {s: self.model.parametrisation[s] for s in self.model.states + self.model.inputs}
        for symbol, (u, i) in self.extension_states.items():
            expression = self.model.parametrisation[u]
            for _ in range(i):
                expression = chain_derivative(expression, self.m)
            phi[symbol] = expression
        return phi

    def _order(self, symbol):
        return derivative_order(self._phi_of[symbol])

    @cached_property
    def x_d(self):
        """Components of z whose Φ depends on ỹ only (§III-C)."""
        return tuple(c for c in self.z if self._order(c) <= self.k)

    @cached_property
    def u_d(self):
        """Components of z whose Φ depends on ν (§III-C): the direct NR's input when
        :attr:`split` holds."""
        return tuple(c for c in self.z if self._order(c) == self.k + 1)

    @property
    def split(self):
        """Whether z = (x_d, u_d) with m components in u_d (Assumptions 3 and 4 of §III-C):
        the direct NR then applies and the controls are u̇_d."""
        return (len(self.u_d) == self.m and len(self.x_d) == self.m * (self.k + 1)
                and len(self.x_d) + len(self.u_d) == len(self.z))

    @cached_property
    def controls(self):
        """Symbols of the applied controls: u̇_d when :attr:`split` holds (``thetadot`` prints
        as θ̇), else the top derivative u_j^(e_j) of each input (u_j itself if e_j = 0)."""
        if self.split:
            return tuple(self._control_of(c) for c in self.u_d)
        return tuple(derivative_symbol(u, self.extension_orders[u]) for u in self.model.inputs)

    def _control_of(self, component):
        if component in self.extension_states:
            u, i = self.extension_states[component]
            return derivative_symbol(u, i + 1)
        return derivative_symbol(component, 1)

    def assumptions(self):
        """The four assumptions of §III-C for this chain, as ``(number, statement, holds,
        detail)`` rows.

        1. Φ does not depend on derivatives of ν (Φ = Φ(ỹ, ν));
        2. y = h(x) does not depend on u;
        3. x does not depend on ν in Φ, for x = x_d and u = u_d of z, as the paper takes
           them (§IV: u = (θ, v) for the unicycle, (δ, a) for the bicycle);
        4. z and w = (ỹ, ν) have the same dimension and ∂Φ/∂w has full rank.

        A declaration that fails 1 or 4 is refused when it is made (the chain needs them);
        3 decides whether the direct NR applies (:attr:`split`).
        """
        names = ", ".join(c.name for c in self.u_d)
        split = (f"with u = u_d = ({names}) and x = x_d the rest of z" if self.split else
                 f"{len(self.u_d)} components of z depend on ν = y^({self.k + 1}) ({names}), "
                 f"more than the m = {self.m} a choice of u could take")
        return [
            (1, "Φ = Φ(ỹ, ν)", True, f"every component of z uses y up to y^({self.k + 1}) "
                                    f"at most"),
            (2, "y = h(x)", True, "the flat output is declared in the states"),
            (3, "x does not depend on ν", self.split, split),
            (4, "dim z = dim w, ∂Φ/∂w invertible", True,
             f"{len(self.z)} = m(k+2) = {self.m * (self.k + 2)}; Ψ(Φ(w)) = w checked"),
        ]

    @derived
    def recovered(self):
        """``{input: expression in z and the controls}`` for the inputs that are not
        extended: solved from the dynamics when :attr:`split` holds, else the controls."""
        if not self.split:
            return {}
        dynamics = dict(zip(self.model.states, self.model.dynamics, strict=True))
        equations = [dynamics[c] - self._control_of(c) for c in self.u_d
                     if c in self.model.states]
        solutions = sp.solve(equations, self.recovered_inputs, dict=True)
        if len(solutions) != 1:
            raise ParameterError("dynamics", f"the inputs {self.recovered_inputs} are not "
                                             f"determined uniquely by u̇_d = {self.controls}")
        return solutions[0]

    @derived
    def vector_field(self):
        """ż = F(z, controls): the dynamically extended model."""
        field = [f.subs(self.recovered) for f in self.model.dynamics]
        for u, i in self.extension_states.values():
            field.append(derivative_symbol(u, i + 1))
        return sp.Matrix(field)

    @derived
    def flag(self):
        """``[y, ẏ, …, y^(k+2)]`` along F: Lie derivatives of h (the last one needs the
        controls)."""
        allowed = set(self.z) | set(self.model.parameters)
        derivatives = [self.model.flat_output]
        for j in range(1, self.k + 3):
            derivatives.append((derivatives[-1].jacobian(self.z) * self.vector_field)
                               .applyfunc(simplified))
            extra = derivatives[-1].free_symbols - allowed
            if j <= self.k + 1 and extra:
                raise ParameterError(
                    "parametrisation",
                    f"y^({j}) along the dynamics needs {sorted(map(str, extra))}, which are "
                    f"not in z = {self.z}: the declaration is inconsistent, or Ψ is not a "
                    f"function of z and Φ cannot be inverted on z (Assumption 4 of §III-C)")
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
        return sp.Matrix([self._phi_of[c] for c in self.z])

    def in_z(self, expression):
        """``expression`` (in w) at w = Ψ(z), simplified."""
        return expression.xreplace(dict(zip(self.w, self.psi, strict=True))).applyfunc(simplified)

    @derived
    def predictor(self):
        """g(z) = Σ_{i=0}^{k+1} T^i/i! y^(i)(z): the chain's exact ŷ(t+T) (§II-A) in z."""
        return sum((T**i / sp.factorial(i) * self.flag[i] for i in range(self.k + 2)),
                   sp.zeros(self.m, 1))

    @derived
    def dg_du(self):
        """∂g/∂u_d, the Jacobian the direct NR inverts (eq. controller); only when
        :attr:`split` holds.

        Computed as T^(k+1)/(k+1)! ∂y^(k+1)/∂u_d: with the split, ỹ(z) does not depend on
        u_d (§III-C, ∂ỹ/∂u = 0 from the block structure of dΨ/dz), an identity sympy's
        simplification does not always find by itself.
        """
        if not self.split:
            raise ParameterError("controller", self.split_failure())
        return (T ** (self.k + 1) / sp.factorial(self.k + 1)
                * self.flag[self.k + 1].jacobian(self.u_d)).applyfunc(simplified)

    def split_failure(self):
        """Why z does not split into (x_d, u_d) (Assumption 3 of §III-C), in one sentence."""
        on_nu = [c.name for c in self.model.states if self._order(c) == self.k + 1]
        return (f"the direct NR needs z = (x_d, u_d) with {self.m} components of z depending "
                f"on ν = y^({self.k + 1}) (Assumption 3 of §III-C: x does not depend on ν), "
                f"but for the {self.model.name} {len(self.u_d)} do "
                f"({', '.join(c.name for c in self.u_d)}; of the model state: "
                f"{', '.join(on_nu) or 'none'}); use the controller 'flat' or 'modified'")

    @derived
    def singular_factors(self):
        """Factors of the numerator and denominator of det(∂g/∂u_d) (of det ∂Φ_c/∂ν̇, Φ of the
        controls, when :attr:`split` does not hold) that depend on z.

        The loop is singular where one of them vanishes (unicycle ``v``; bicycle ``v``
        and ``cos δ``).
        """
        jacobian = self.dg_du if self.split else self.du_dnu
        numerator, denominator = sp.fraction(sp.factor(simplified(jacobian.det())))
        return tuple(factor for part in (numerator, denominator)
                     for factor, _ in sp.factor_list(part)[1]
                     if factor.free_symbols & set(self.z))

    @property
    def nu_dot(self):
        """The symbols of ν̇ = y^(k+2)."""
        return flat_output_derivatives(self.m, self.k + 2)[-1]

    @derived
    def u_d_dot_flat(self):
        """Φ of the controls in w and ν̇ = y^(k+2): u̇_d = ∂u_d/∂ỹ · ỹ̇ + ∂u_d/∂ν · ν̇ when
        :attr:`split` holds."""
        phi = self._phi_of
        if self.split:
            tops = [phi[c] for c in self.u_d]
        else:
            tops = [phi[derivative_symbol(u, e - 1)] if e else None
                    for u, e in self.extension_orders.items()]
        controls = sp.Matrix([phi[u] if top is None else chain_derivative(top, self.m)
                              for u, top in zip(self.model.inputs if not self.split else self.u_d,
                                                tops, strict=True)])
        curvature = [sp.simplify(sp.diff(c, a, b)) for c in controls for a in self.nu_dot
                     for b in self.nu_dot]
        if any(value != 0 for value in curvature):
            raise ParameterError("parametrisation", f"Φ of the controls {self.controls} is not "
                                 f"affine in ν̇ = y^({self.k + 2}); the NR law of §III cannot "
                                 f"be solved for them")
        return controls

    @derived
    def du_dnu(self):
        """∂u_d/∂ν at w = Ψ(z) (§III-C): ∂Φ_c/∂ν̇, the gain from ν̇ to the controls."""
        return self.in_z(self.u_d_dot_flat.jacobian(self.nu_dot))

    @derived
    def extra_terms(self):
        """∂u_d/∂ỹ · ỹ̇ at w = Ψ(z): the terms by which "flat" differs from "direct" (§III-C);
        Φ of the controls at ν̇ = 0."""
        return self.in_z(self.u_d_dot_flat.xreplace({s: 0 for s in self.nu_dot}))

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
