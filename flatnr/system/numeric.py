"""Numeric functions of a declared model, lambdified from its chain and controllers.

Parameter values are substituted before lambdify; each function is generated once
per model object. Scalar functions (math module) take and return plain floats; vector
functions (numpy) take arrays of shape ``(len(arguments), …)`` column by column and
return arrays of shape ``(len(outputs), …)``. The parts the compiled core is generated
from (:meth:`NumericModel.parts`) keep the parameters as trailing arguments instead,
so the generated code depends on the declaration only and the values are passed at run
time (:attr:`NumericModel.parameter_array`).
"""

import numpy as np
import sympy as sp

from ..symbols import T, alpha


def _lambdify(arguments, expressions, *, vector):
    function = sp.lambdify(arguments, expressions, modules="numpy" if vector else "math",
                           cse=True)
    if not vector:
        return function

    def evaluate(*values):
        shape = np.broadcast_shapes(*(np.shape(value) for value in values))
        return np.array([np.broadcast_to(output, shape) for output in function(*values)],
                        dtype=float)

    return evaluate


class NumericModel:
    """The numeric functions of ``model`` (a :class:`flatnr.FlatModel`) at its parameter values.
    """

    def __init__(self, model):
        self.model = model
        self.chain = model.chain
        self._functions = {}

    def __repr__(self):
        return f"<NumericModel of the {self.model.name}>"

    @property
    def parameters(self):
        """The parameter symbols in the order the compiled core takes their values (by name)."""
        return tuple(sorted(self.model.parameters, key=lambda symbol: symbol.name))

    @property
    def parameter_array(self):
        """The parameter values in the order of :attr:`parameters`, shape (len(parameters),)."""
        values = self.model.parameter_values
        return np.array([values[symbol] for symbol in self.parameters], dtype=float)

    def parts(self, controller):
        """The scalar (math module) functions the compiled core is generated from, each with
        the :attr:`parameters` as trailing arguments (values not substituted):

        * ``controls(*z, *r_ahead, alpha, T, *p)``: u̇_d of ``controller``, ``r_ahead`` the
          reference as it reads it (:meth:`arguments`);
        * ``inputs(*z, *u̇_d, *p)``: the model inputs u (extended ones are components of z);
        * ``dynamics(*x, *u, *p)``: the model's f(x, u);
        * ``extension(*z, *u̇_d, *p)``: the rates of the components of z beyond x (the
          controller's integrators, the dynamically extended inputs);
        * ``singular(*z, *p)``: the singular product of ∂g/∂u_d;
        * ``field(*z, *r_ahead, alpha, T, *p)``: :meth:`closed_loop`'s F(z, r(t+T)), the
          others composed and simplified by sympy (the paper's loop, :func:`flatnr.simulate`
          without real conditions).

        Returns
        -------
        dict of str to function
        """
        key = ("parts", controller)
        if key not in self._functions:
            chain, model, p = self.chain, self.model, list(self.parameters)
            rows = len(model.states)
            expressions = {
                "controls": ([*self.arguments(controller), *p], model.controllers[controller]),
                "inputs": ([*chain.z, *chain.controls, *p],
                           [chain.recovered.get(u, u) for u in model.inputs]),
                "extension": ([*chain.z, *chain.controls, *p], chain.vector_field[rows:, :]),
            }
            self._functions[key] = {
                name: _lambdify(arguments, tuple(sp.sympify(e) for e in values), vector=False)
                for name, (arguments, values) in expressions.items()}
            self._functions[key]["singular"] = _lambdify(
                [*chain.z, *p], sp.Mul(*chain.singular_factors), vector=False)
            self._functions[key]["dynamics"] = self.dynamics()
            self._functions[key]["field"] = _lambdify(
                [*self.arguments(controller), *p], tuple(self.closed_loop_field(controller)),
                vector=False)
        return self._functions[key]

    def dynamics(self):
        """Scalar f(x, u): ``f(*x, *u, *p) -> tuple`` with the :attr:`parameters` as trailing
        arguments (math module); the plant of the compiled core."""
        if "dynamics" not in self._functions:
            model = self.model
            self._functions["dynamics"] = _lambdify(
                [*model.states, *model.inputs, *self.parameters], tuple(model.dynamics),
                vector=False)
        return self._functions["dynamics"]

    def _function(self, key, arguments, expressions, *, vector):
        if (key, vector) not in self._functions:
            values = self.model.parameter_values
            if isinstance(expressions, sp.MatrixBase | list | tuple):
                expressions = tuple(sp.sympify(e).xreplace(values) for e in expressions)
            else:
                expressions = expressions.xreplace(values)
            self._functions[key, vector] = _lambdify(arguments, expressions, vector=vector)
        return self._functions[key, vector]

    def arguments(self, controller):
        """The arguments of the closed loop of ``controller``: ``[*z, *reference, alpha, T]``,
        the reference as the law reads it
        (:meth:`flatnr.system.controllers.Controllers.reference_symbols`)."""
        return [*self.chain.z, *self.model.controllers.reference_symbols(controller), alpha, T]

    def reference_reader(self, controller, reference):
        """The reference as ``controller`` reads it at one time: ``read(t, T)`` → tuple of
        floats, r(t + T) (``reference.position``) for a law of the reference ahead, else
        r(t), ṙ(t), …, r^(q)(t) (``reference.jet(q)``, q of
        :meth:`~flatnr.system.controllers.Controllers.reference_order`)."""
        order = self.model.controllers.reference_order(controller)
        if order is None:
            position = reference.position
            return lambda time, horizon: position(time + horizon)
        jet = reference.jet(order)
        return lambda time, horizon: jet(time)

    def closed_loop_field(self, controller):
        """ż = F(z, r(t+T)) of ``controller`` as a sympy Matrix (parameters not substituted)."""
        controls = self.model.controllers[controller]
        return self.chain.vector_field.xreplace(dict(zip(self.chain.controls, controls,
                                                         strict=True)))

    def closed_loop(self, controller):
        """Scalar ż = F(z, r(t+T)): ``f(*z, *r_ahead, alpha, T) -> tuple`` (math module),
        ``r_ahead`` the reference as ``controller`` reads it (:meth:`arguments`)."""
        return self._function(("closed_loop", controller), self.arguments(controller),
                              self.closed_loop_field(controller), vector=False)

    def singular_product(self):
        """Scalar product of the singular factors at z: it changes sign on the singular set."""
        return self._function("singular", self.chain.z, sp.Mul(*self.chain.singular_factors),
                              vector=False)

    def controls(self, controller, z, r_ahead, alpha_value, T_value):
        """u̇_d of ``controller`` (§III, eq. closed-loop-controller).

        Parameters
        ----------
        controller : str
            A controller name of ``model.controllers.names``.
        z : array_like, shape (len(z), …)
            Closed-loop states, one per column.
        r_ahead : array_like, shape (m, …) or ((q + 1) m, …)
            The reference ahead r(t+T) at the same columns, or, for a law of the
            reference's derivatives (:meth:`arguments`), r, ṙ, …, r^(q) at t.
        alpha_value, T_value : float
            The speedup and the horizon [s].

        Returns
        -------
        numpy.ndarray, shape (m, …)
        """
        function = self._function(("controls", controller), self.arguments(controller),
                                  self.model.controllers[controller], vector=True)
        return function(*z, *r_ahead, alpha_value, T_value)

    def inputs(self, z, controls):
        """The model inputs u from z, shape (len(z), …), and u̇_d, shape (m, …): the extended
        inputs are components of z, the others are recovered from the dynamics.

        Returns
        -------
        numpy.ndarray, shape (len(model.inputs), …)
        """
        chain = self.chain
        expressions = [chain.recovered.get(u, u) for u in self.model.inputs]
        return self._function("inputs", [*chain.z, *chain.controls], expressions,
                              vector=True)(*z, *controls)

    def psi(self, z):
        """w = Ψ(z) (§III-C): z of shape (len(z), …) to w of shape (m(k+2), …)."""
        return self._function("psi", self.chain.z, self.chain.psi, vector=True)(*z)

    def phi(self, w):
        """z = Φ(w) (§III-C): w of shape (m(k+2), …) to z of shape (len(z), …)."""
        return self._function("phi", list(self.chain.w), self.chain.phi, vector=True)(*w)

    def predictor(self, z, T_value):
        """ŷ(t+T) = g(z) (§II-A's predictor on the chain): z of shape (len(z), …) and the
        horizon [s] to shape (m, …)."""
        return self._function("predictor", [*self.chain.z, T], self.chain.predictor,
                              vector=True)(*z, T_value)

    def extra_terms(self, z):
        """∂u_d/∂ỹ · ỹ̇ at z (§III-C): shape (len(z), …) to (m, …)."""
        return self._function("extra_terms", self.chain.z, self.chain.extra_terms,
                              vector=True)(*z)

    def expression(self, expression, arguments):
        """Any sympy ``expression`` of ``arguments`` (symbols), parameters substituted, as a
        vector function of the arguments' values."""
        key = ("expression", sp.srepr(expression), tuple(map(sp.srepr, arguments)))
        return self._function(key, list(arguments), sp.Matrix(expression), vector=True)

    def field(self):
        """ż = F(z, u̇_d), vector function of ``(*z, *controls)``."""
        return self._function("field", [*self.chain.z, *self.chain.controls],
                              self.chain.vector_field, vector=True)
