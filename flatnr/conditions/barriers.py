"""A safety filter on the flat chain by high-order control barrier functions (HOCBF).

The "flat" NR controller sets ν̇ = y^(k+2), the top of the trivial chain ỹ = (y, …, y^(k)),
ν = y^(k+1) (§III, eq. closed-loop-controller). A constraint h(y) >= 0 on the flat output
has relative degree k+2 with respect to ν̇ along that chain, so the HOCBF sequence

    ψ_0 = h,   ψ_i = ψ̇_(i-1) + γ_i ψ_(i-1),   i = 1 … k+1,

(time derivatives along the chain, :func:`flatnr.symbols.chain_derivative`) ends in a
condition affine in ν̇:

    ψ_(k+2) = ψ̇_(k+1) + γ_(k+2) ψ_(k+1) = a(w)·ν̇ + b(w) >= 0,   a = ∇h(y).

The class-K functions are linear, α_i(ψ) = γ_i ψ with gains γ_i > 0 [1/s]
(:data:`DEFAULT_GAIN` each unless given). If ψ_0(0), …, ψ_(k+1)(0) >= 0 and the condition
holds at all times, h(y(t)) >= 0 for all t >= 0 (in continuous time; under forward Euler
up to O(dt)).

The minimal correction of a nominal ν̇ for one barrier is the Euclidean projection onto
the half-space {a·ν̇ + b >= 0}, in closed form:

    ν̇_safe = ν̇ + max(0, -(a·ν̇ + b)) a / ‖a‖²,

the solution of the QP min ‖ν̇_safe - ν̇‖² s.t. a·ν̇_safe + b >= 0. For several barriers
the projections are applied in turn, in the order given (one pass): the result satisfies
the last barrier's condition exactly, and an earlier one only if the later corrections do
not undo it (for instance when the normals a_i are orthogonal). This is not the QP
optimum with all the constraints in general, and it is not guaranteed to be feasible
for all of them; a QP solver (e.g. OSQP) gives that, outside the compiled core.

The filtered law is a sympy Matrix of u̇_d (u̇_d = ∂u_d/∂ỹ·ỹ̇ + ∂u_d/∂ν·ν̇_safe, §III-C) in
z, r_i = r_i(t+T), α, T and the model's parameters, so that
``model.with_controller(filtered_name("flat"), law)`` runs it in the compiled Euler core
of :mod:`flatnr.simulation.kernels` (sympy's Max prints as ``max``, which numba compiles).

No maintained library derives HOCBFs on a flat chain symbolically; this module is
written by hand.
"""

import math

import numpy as np
import sympy as sp

from ..errors import ParameterError, is_real, require_number
from ..symbols import T, alpha, chain_derivative, flat_output_derivatives, reference_ahead

DEFAULT_GAIN = 1.0
"""The gain γ_i [1/s] of every linear class-K function ψ ↦ γ_i ψ unless given."""
SUFFIX = "+barrier"
"""Appended to the nominal controller's name to name the filtered law."""


def _gains(gains):
    if gains is None:
        return None
    if is_real(gains):
        return (require_number("gains", gains, "give positive gains γ_i [1/s]"),)
    if isinstance(gains, str) or not hasattr(gains, "__len__") or len(gains) == 0:
        raise ParameterError("gains", f"give a positive number or a sequence of k+2 positive "
                                      f"gains γ_1 … γ_(k+2) [1/s], got {gains!r}")
    return tuple(require_number(f"gains[{i}]", g, "give positive gains γ_i [1/s]")
                 for i, g in enumerate(gains))


class Barrier:
    """A constraint h(y) >= 0 on the flat output y, with the gains of its HOCBF.

    Subclasses give :meth:`function`; see :class:`HalfPlane` and :class:`Disc`.

    Parameters
    ----------
    gains : float or sequence of float, optional
        The gains γ_1 … γ_(k+2) [1/s] of the linear class-K functions, for a model of chain
        order k; one number is used for all of them; default :data:`DEFAULT_GAIN` each.

    Raises
    ------
    ParameterError
        For a gain that is not a finite number > 0.
    """

    def __init__(self, *, gains=None):
        self._given_gains = _gains(gains)

    def function(self, y):
        """h(y), a sympy expression of the flat output ``y`` (a sympy Matrix (m, 1))."""
        raise NotImplementedError

    @property
    def dimension(self):
        """The number of flat output components the barrier is defined for."""
        raise NotImplementedError

    def gains(self, k):
        """γ_1 … γ_(k+2) for a chain of order ``k``, as sympy numbers.

        Raises
        ------
        ParameterError
            When a sequence of gains of another length than k+2 was given.
        """
        given = self._given_gains or (DEFAULT_GAIN,)
        if len(given) == 1:
            given = given * (k + 2)
        if len(given) != k + 2:
            raise ParameterError("gains", f"a chain of order k = {k} needs k+2 = {k + 2} "
                                          f"gains γ_1 … γ_{k + 2}, got {len(given)}")
        return tuple(sp.nsimplify(g) if float(g).is_integer() else sp.Float(g) for g in given)

    def _check(self, model):
        if model.chain.m != self.dimension:
            raise ParameterError("barriers", f"{self!r} is defined for a flat output of "
                                             f"{self.dimension} components, the {model.name}'s "
                                             f"has {model.chain.m}")

    def sequence(self, model):
        """ψ_0 … ψ_(k+1) in the flat state w = (ỹ, ν) of ``model``'s chain (sympy).

        Raises
        ------
        ParameterError
            When the barrier does not fit the model's flat output or chain order.
        """
        self._check(model)
        chain = model.chain
        gains = self.gains(chain.k)
        y = sp.Matrix(flat_output_derivatives(chain.m, 0)[0])
        psi = [sp.expand(self.function(y))]
        for i in range(chain.k + 1):
            psi.append(sp.expand(chain_derivative(psi[-1], chain.m) + gains[i] * psi[-1]))
        return psi

    def condition(self, model):
        """``(a, b)``: the last HOCBF condition ψ_(k+2) = a·ν̇ + b >= 0, in w.

        Returns
        -------
        a : sympy.Matrix, shape (m, 1)
            The coefficient of ν̇ = y^(k+2): the gradient ∇h(y).
        b : sympy expression
            The rest, in ỹ and ν.
        """
        chain = model.chain
        psi = self.sequence(model)
        top = sp.Matrix(flat_output_derivatives(chain.m, chain.k + 2)[-1])
        last = sp.expand(chain_derivative(psi[-1], chain.m) + self.gains(chain.k)[-1] * psi[-1])
        a = sp.Matrix([last.coeff(s) for s in top])
        b = sp.expand(last - (a.T * top)[0])
        return a, b


class HalfPlane(Barrier):
    """Keep the flat output in the half-plane ``normal · y + offset >= 0``.

    Parameters
    ----------
    normal : sequence of float, shape (m,)
        A non-zero normal [1], pointing into the safe side.
    offset : float
        The offset [m]: h(y) = normal · y + offset [m · ‖normal‖].
    gains : float or sequence of float, optional
        See :class:`Barrier`.

    Raises
    ------
    ParameterError
        For a zero or non-finite normal, or a non-finite offset.
    """

    def __init__(self, normal, offset, *, gains=None):
        super().__init__(gains=gains)
        self.normal = _vector("normal", normal, "the normal's components, e.g. (1, 0)",
                              "give finite components")
        if not any(self.normal):
            raise ParameterError("normal", "must not be zero; give the direction of the safe "
                                           "side, e.g. (1, 0) for p_x >= -offset")
        self.offset = require_number("offset", offset, "give a finite offset [m]",
                                     positive=False)

    def __repr__(self):
        return f"HalfPlane(normal={self.normal}, offset={self.offset})"

    @property
    def dimension(self):
        return len(self.normal)

    def function(self, y):
        return sum((sp.nsimplify(n) * c for n, c in zip(self.normal, y, strict=True)),
                   sp.nsimplify(self.offset))


class Disc(Barrier):
    """Keep the flat output outside the disc of ``centre`` and ``radius``:
    h(y) = ‖y - centre‖² - radius² >= 0 (the squared distance is smooth everywhere).

    Parameters
    ----------
    centre : sequence of float, shape (m,)
        The centre [m].
    radius : float
        The radius [m], > 0.
    gains : float or sequence of float, optional
        See :class:`Barrier`.

    Raises
    ------
    ParameterError
        For a non-finite centre or a radius that is not a finite number > 0 (or whose
        square overflows).
    """

    def __init__(self, centre, radius, *, gains=None):
        super().__init__(gains=gains)
        self.centre = _vector("centre", centre, "the centre's coordinates, e.g. (2, 2)",
                              "give finite coordinates [m]")
        self.radius = require_number("radius", radius, "give the radius [m] > 0")
        for name, value in (("radius", self.radius), ("centre", max(map(abs, self.centre)))):
            if not math.isfinite(value * value):
                raise ParameterError(name, f"{value:g} m squared overflows h(y) = |y - centre|² "
                                           f"- radius²; give a value below 1e154 m")

    def __repr__(self):
        return f"Disc(centre={self.centre}, radius={self.radius})"

    @property
    def dimension(self):
        return len(self.centre)

    def function(self, y):
        return (sum((c - sp.nsimplify(o)) ** 2 for c, o in zip(y, self.centre, strict=True))
                - sp.nsimplify(self.radius) ** 2)


def _vector(name, value, what, finite):
    """``value`` as a non-empty tuple of finite floats, else ParameterError naming ``name``
    (``what`` says what to give, ``finite`` what a bad component needs)."""
    if isinstance(value, str | dict | set | frozenset) or not hasattr(value, "__len__") \
            or (isinstance(value, np.ndarray) and value.ndim != 1) or len(value) == 0:
        raise ParameterError(name, f"give {what}, got {value!r}")
    return tuple(require_number(f"{name}[{i}]", c, finite, positive=False)
                 for i, c in enumerate(value))


def _barriers(barriers):
    if isinstance(barriers, Barrier):
        return (barriers,)
    if isinstance(barriers, str | dict | set | frozenset):
        raise ParameterError("barriers", f"give a Barrier or a sequence of them, got "
                                         f"{barriers!r}")
    try:
        barriers = tuple(barriers)
    except TypeError:
        raise ParameterError("barriers", f"give a Barrier or a sequence of them, got "
                                         f"{barriers!r}") from None
    if not barriers or not all(isinstance(b, Barrier) for b in barriers):
        raise ParameterError("barriers", f"give at least one flatnr.barriers.HalfPlane, Disc "
                                         f"or other Barrier, got {barriers!r}")
    return barriers


def checked(barriers):
    """``barriers`` as a tuple of :class:`Barrier` (one or a sequence of them).

    Raises
    ------
    ParameterError
        For anything else, including an empty sequence (pass None for no filter).
    """
    return _barriers(barriers)


def check_start(model, barriers, z0):
    """ParameterError naming ``barriers`` when the start z0 violates one: h(y(0)) < 0 (the
    flat output starts on the unsafe side, where the filter cannot keep it safe)."""
    for barrier in barriers:
        h = float(sequence_values(model, barrier, z0)[0])
        if not h >= 0:
            start = ", ".join(f"{value:.6g}" for value in model.numeric.psi(
                np.asarray(z0, dtype=float))[:model.chain.m])
            raise ParameterError("barriers", f"the start y(0) = ({start}) violates {barrier!r}"
                                             f" (h = {h:.6g} < 0); start on its safe side "
                                             f"(the initial values) or move the barrier")


def _floats(expression):
    """``expression`` with every rational constant whose numerator or denominator would not
    fit in a 64-bit integer as a float: numba types an integer literal as int64."""
    large = {q: sp.Float(q) for q in expression.atoms(sp.Rational)
             if max(abs(q.p), abs(q.q)) >= 2**62}
    return expression.xreplace(large) if large else expression


def _in_z(model, expression):
    chain = model.chain
    return expression.xreplace(dict(zip(chain.w, chain.psi, strict=True)))


def nominal_nu_dot(model, controller="flat"):
    """ν̇ = y^(k+2) of the nominal ``controller``, in z, r_i, α, T (sympy Matrix (m, 1)).

    For "flat", ν̇ = α (∂g/∂ν)^{-1} e (eq. closed-loop-controller); for another controller,
    ν̇ = (∂u_d/∂ν)^{-1} (u̇_d - ∂u_d/∂ỹ·ỹ̇), the inverse of the map of §III-C.
    """
    chain = model.chain
    if controller == "flat":
        gain = sp.factorial(chain.k + 1) / T ** (chain.k + 1)
        return alpha * gain * (reference_ahead(chain.m) - chain.predictor)
    controls = model.controllers[model.controllers.check(controller)]
    return chain.du_dnu.inv() * (controls - chain.extra_terms)


def safe_nu_dot(model, barriers, controller="flat"):
    """ν̇ after the projections onto the barriers' half-spaces, in z, r_i, α, T.

    ν̇ ← ν̇ + max(0, -(a·ν̇ + b)) a / ‖a‖² for each barrier in turn (see the module
    docstring: not the QP optimum for several barriers).

    Raises
    ------
    ParameterError
        For barriers that are not :class:`Barrier` objects or do not fit the model.
    """
    nu_dot = nominal_nu_dot(model, controller)
    for barrier in _barriers(barriers):
        a, b = barrier.condition(model)
        a, b = _in_z(model, a), _in_z(model, b)
        slack = (a.T * nu_dot)[0] + b
        nu_dot = nu_dot + sp.Max(0, -slack) * a / (a.T * a)[0]
    return nu_dot


def filtered_law(model, barriers, controller="flat"):
    """u̇_d of ``controller`` with ν̇ filtered by ``barriers`` (a sympy Matrix (m, 1)).

    u̇_d = ∂u_d/∂ỹ·ỹ̇ + ∂u_d/∂ν·ν̇_safe (§III-C), in z, r_i = r_i(t+T), α, T and the
    parameters: the argument of :meth:`flatnr.FlatModel.with_controller`.
    """
    chain = model.chain
    return _floats(chain.extra_terms + chain.du_dnu * safe_nu_dot(model, barriers, controller))


def filtered_name(controller="flat"):
    """The name of the filtered law of ``controller``: ``"flat+barrier"`` for "flat"."""
    return f"{controller}{SUFFIX}"


def filtered_model(model, barriers, controller="flat"):
    """A copy of ``model`` with the controller :func:`filtered_name` (``controller``) =
    :func:`filtered_law`; run it with ``simulate(..., controller=filtered_name(...))``.

    Raises
    ------
    ParameterError
        For an unknown controller, one of the reference's derivatives ("flat-ff"), or
        barriers that do not fit the model.
    """
    if model.controllers.reference_order(controller) is not None:
        raise ParameterError("controller", f"the barriers filter a law of the reference ahead "
                                           f"r(t+T); {controller!r} reads the reference's "
                                           f"derivatives: use 'flat' or 'modified'")
    return model.with_controller(filtered_name(controller), filtered_law(model, barriers,
                                                                         controller))


def values(simulation, barriers):
    """h(y(t)) of each barrier at the samples of ``simulation``.

    Returns
    -------
    numpy.ndarray, shape (N, len(barriers))
        One column per barrier; >= 0 where the constraint holds.
    """
    barriers = _barriers(barriers)
    model = simulation.model
    m = model.chain.m
    y = sp.Matrix(flat_output_derivatives(m, 0)[0])
    for barrier in barriers:
        barrier._check(model)
    function = sp.lambdify(list(y), [b.function(y) for b in barriers], "numpy")
    positions = simulation.w[:, :m].T
    return np.array([np.broadcast_to(value, positions.shape[1:])
                     for value in function(*positions)], dtype=float).T


def sequence_values(model, barrier, z):
    """ψ_0 … ψ_(k+1) of ``barrier`` at closed-loop states ``z`` (columns).

    A run is certified safe from z0 when every ψ_i(z0) >= 0 (then the filter keeps them so).

    Parameters
    ----------
    z : array_like, shape (len(z),) or (len(z), N)

    Returns
    -------
    numpy.ndarray, shape (k+2,) or (k+2, N)
    """
    expressions = sp.Matrix([_in_z(model, psi) for psi in barrier.sequence(model)])
    return model.numeric.expression(expressions, model.chain.z)(*np.asarray(z, dtype=float))


def _at_samples(simulation, expression):
    model = simulation.model
    r_ahead = simulation.reference_ahead.T
    arguments = [*model.chain.z, *reference_ahead(model.chain.m), alpha, T]
    function = model.numeric.expression(expression, arguments)
    return function(*simulation.z.T, *r_ahead, simulation.alpha, simulation.T).T


def effort(simulation, barriers, controller="flat"):
    """‖ν̇_safe - ν̇_nominal‖ at the samples of ``simulation``: the filter's correction.

    Parameters
    ----------
    simulation : flatnr.simulation.Simulation
        A run (filtered or not: the correction is evaluated along its states).
    barriers : Barrier or sequence of Barrier
    controller : str
        The nominal controller the filter corrects.

    Returns
    -------
    numpy.ndarray, shape (N,)
        In the units of y^(k+2) ([m/s³] for the vehicles); 0 where no barrier binds.
    """
    model = simulation.model
    difference = safe_nu_dot(model, barriers, controller) - nominal_nu_dot(model, controller)
    return np.hypot.reduce(_at_samples(simulation, difference), axis=1) \
        if model.chain.m > 1 else np.abs(_at_samples(simulation, difference)[:, 0])


def conditions(simulation, barriers, controller="flat"):
    """ψ_(k+2) = a·ν̇_safe + b of each barrier at the samples (>= 0 where it is met).

    Returns
    -------
    numpy.ndarray, shape (N, len(barriers))
    """
    model = simulation.model
    nu_dot = safe_nu_dot(model, barriers, controller)
    rows = []
    for barrier in _barriers(barriers):
        a, b = barrier.condition(model)
        rows.append((_in_z(model, a).T * nu_dot)[0] + _in_z(model, b))
    return _at_samples(simulation, sp.Matrix(rows))

