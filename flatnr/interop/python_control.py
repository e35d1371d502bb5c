"""python-control both ways: the NR closed loop as a ``control.NonlinearIOSystem``, and a
trajectory planned by ``control.flatsys`` as a :class:`flatnr.Reference`.

:func:`to_nlsys` wraps the closed loop ż = F(z, r(t+T)) of a declared model under an NR
controller (§III: the flat chain and its controllers; §II-A: the predictor whose error
the law drives to zero) so that python-control's ``input_output_response``,
``find_eqpt`` and ``linearize`` run on it. :func:`reference_from_trajectory` reads the
flat flag of a ``control.flatsys.SystemTrajectory`` (the coefficients of its basis) as
r(t) and all its derivatives, e.g. to track a ``point_to_point`` plan with
:func:`flatnr.simulate`. The other direction of a model, its extended system as a
``control.flatsys.FlatSystem``, is :meth:`flatnr.FlatModel.flatsys`.

python-control has no reader of a trajectory's flag as a function of time beyond
``SystemTrajectory.eval`` (states and inputs at given times); the sums over the basis
here are written by hand, exactly (sympy) for its polynomial bases.
"""

import math

import numpy as np
import sympy as sp

from ..errors import ParameterError, TrajectoryError, require_number
from ..simulation.run import arguments
from ..symbols import t
from ..system.catalogue import get_model
from ..system.names import initial_keyword
from ..system.references import Reference, constant

_NO_STEP = math.ulp(0.0)
"""The step handed to :func:`flatnr.simulation.arguments`, which checks 0 < dt < T: a
continuous-time system has no step, and the smallest positive float passes for any T."""


def _checked_name(name):
    """``name`` if it is None or a non-empty string, else ParameterError naming it."""
    if name is not None and not (isinstance(name, str) and name.strip()):
        raise ParameterError("name", f"give a non-empty string or None, got {name!r}")
    return name


def _gains(params):
    """α and T from a system's parameters, checked (they may come from ``params=``)."""
    return (require_number("alpha", params["alpha"], "the speedup must be positive"),
            require_number("T", params["T"], "the prediction horizon must be positive"))


def to_nlsys(model, reference, alpha, T, *, controller="flat", name=None):
    """The NR closed loop ż = F(z, r(t+T)) of ``model`` as a python-control system (§III).

    The state is the closed-loop state z of the flat chain (the model state, then the
    extended inputs, §III); the controller's u̇_d is substituted in the extended
    dynamics, and the reference ahead r(t+T) enters the law through the prediction
    error e = r(t+T) - ŷ(t+T) of the chain's predictor (§II-A).

    Parameters
    ----------
    model : FlatModel or str
        The model, or the name of one of the paper's ("unicycle", "bicycle").
    reference : Reference, str or None
        r(t) for the flat output (m components; units of y, m for the vehicles), or
        "sine" / "spiral" (§V): the system then has no inputs and evaluates r(t+T)
        itself, so it is time-varying (pass ``t=`` to ``find_eqpt`` and ``linearize``).
        ``None``: the system has m inputs ``r[0] … r[m-1]``, the reference ahead
        r(t+T) itself, and is time-invariant (``linearize`` then also gives
        B = ∂F/∂r(t+T)).
    alpha : float
        The speedup α > 0 [1/s].
    T : float
        The prediction horizon T > 0 [s].
    controller : str
        One of :data:`flatnr.system.controllers.CONTROLLERS`, or a law the model was given by
        :meth:`flatnr.FlatModel.with_controller`.
    name : str, optional
        The system's name (default: the model's).

    Returns
    -------
    control.NonlinearIOSystem
        States named as z without "_" (the initial-value keywords of
        :func:`flatnr.simulate` without the 0: ``px, py, theta, v`` for the unicycle,
        ``px, py, theta, v, delta, a`` for the bicycle); outputs ``y[0] … y[m-1]``, the
        flat output y = h(z) (the position ``(p_x, p_y)`` [m] for the vehicles); inputs
        as described under ``reference``. ``params`` holds ``alpha`` and ``T``:
        python-control's ``params={"alpha": …, "T": …}`` overrides them for one call
        (checked like the arguments).

    Raises
    ------
    ParameterError
        For a bad argument, named (as :func:`flatnr.simulate` checks it): an unknown
        model, reference or controller, α or T not one finite number > 0 (also when
        given through ``params``), a reference whose size is not the flat output's, a
        name that is not a non-empty string, no reference for a law of the reference's
        derivatives ("flat-ff": it reads r … r^(k+2) at t, not r(t+T) as inputs).
    TrajectoryError
        From the update function, when F cannot be evaluated or is not finite at a
        state (on the singular set of ∂g/∂u_d, e.g. v = 0 for the vehicles).

    Notes
    -----
    An equilibrium for a constant reference r needs ż = 0; for the unicycle and the
    bicycle that means v = 0, on the singular set, so they have none. The planar point
    mass (k = 0) has one, z = (r, 0), where ``linearize`` gives the matrix of
    :meth:`flatnr.LinearNR.augmented_matrix`.
    """
    import control

    if np.ndim(alpha) or np.ndim(T):
        raise ParameterError("alpha" if np.ndim(alpha) else "T",
                             "must be a number; make one system per value")
    name = _checked_name(name)
    model = get_model(model)
    checked = constant([0.0] * model.chain.m) if reference is None else reference
    model, checked, (alpha,), (T,), _, _ = arguments(model, checked, alpha, T, _NO_STEP, 1.0,
                                                     controller)
    if reference is None and model.controllers.reference_order(controller) is not None:
        raise ParameterError("reference", f"{controller!r} reads the reference's derivatives, "
                                          f"not r(t+T) as inputs; give the reference")
    chain, field = model.chain, model.numeric.closed_loop(controller)
    flat_output = model.numeric.expression(model.flat_output, chain.z)
    states = [initial_keyword(c)[:-1] for c in chain.z]

    def evaluate(time, z, ahead, params):
        gain, horizon = _gains(params)
        values = [float(c) for c in z]
        try:
            rates = np.array(field(*values, *(float(r) for r in ahead), gain, horizon))
            problem = None if np.all(np.isfinite(rates)) else f"ż = {rates.tolist()}"
        except (ArithmeticError, ValueError) as error:
            problem = str(error)
        if problem:
            state = ", ".join(f"{s} = {value:.6g}" for s, value in zip(states, values,
                                                                        strict=True))
            raise TrajectoryError(f"the closed loop cannot be evaluated at t = {float(time):.6g} "
                                  f"s ({problem}): z = ({state}) is on the singular set of "
                                  f"det(∂g/∂u_d) or outside Φ's domain", float(time),
                                  np.array(values))
        return rates

    if reference is None:
        def update(time, z, u, params):
            return evaluate(time, z, u, params)
    else:
        read = model.numeric.reference_reader(controller, checked)

        def update(time, z, u, params):
            return evaluate(time, z, read(time, _gains(params)[1]), params)

    def output(time, z, u, params):
        return flat_output(*z)

    return control.nlsys(
        update, output, name=model.name if name is None else name, states=states,
        inputs=[f"r[{i}]" for i in range(chain.m)] if reference is None else 0,
        outputs=[f"y[{i}]" for i in range(chain.m)],
        params={"alpha": float(alpha), "T": float(T)})


def _polynomial(basis, coefficients):
    """Σ_j c_j φ_j(t) as a sympy expression in :data:`flatnr.t` for the polynomial bases
    of ``control.flatsys`` (None for any other basis)."""
    from control.flatsys import BezierFamily, PolyFamily

    if type(basis) not in (PolyFamily, BezierFamily):
        return None
    u = t / sp.Rational(basis.T)
    c = [sp.Float(float(value), 17) for value in coefficients]
    if type(basis) is PolyFamily:
        return sp.Add(*(c_j * u**j for j, c_j in enumerate(c)))
    n = basis.N - 1
    return sp.Add(*(c_i * sp.binomial(n, i) * u**i * (1 - u) ** (n - i)
                    for i, c_i in enumerate(c)))


def _evaluator(basis, coefficients, var):
    """``f(time, k)``: the k-th derivative of Σ_j c_j φ_j at ``time`` [s], numerically."""
    from control.flatsys import BSplineFamily
    from scipy.interpolate import BSpline

    if type(basis) is BSplineFamily:
        index = 0 if var is None else var
        degree = basis.degree[index]
        spline = BSpline(basis.knotpoints[index], coefficients, degree)
        derivatives = {}

        def spline_derivative(time, k):
            if k > degree:
                return 0.0
            if k not in derivatives:
                derivatives[k] = spline.derivative(k) if k else spline
            return float(derivatives[k](time))

        return spline_derivative

    def derivative(time, k):
        return float(sum(c_j * basis.eval_deriv(j, k, time, var=var)
                         for j, c_j in enumerate(coefficients)))

    return derivative


def reference_from_trajectory(trajectory, *, name=None, start=None):
    """A trajectory planned by ``control.flatsys`` (e.g. ``point_to_point``) as r(t).

    r is the trajectory's flat output, ``zflag[i][0]`` of python-control, i.e.
    ``Σ_j coeffs[i][j] φ_j(t)`` over its basis; r^(k) is the same sum over the k-th
    derivatives of the basis functions, so it exists at every order (not only the
    ``flaglen`` orders of the plan). For a flat system whose flat output is the
    model's y (the position of a vehicle), it is the reference that
    :func:`flatnr.simulate` tracks.

    Parameters
    ----------
    trajectory : control.flatsys.SystemTrajectory
        The plan, with m flat outputs (one coefficient array per output).
    name : str, optional
        The reference's name (default: "<system name> trajectory").
    start : sequence of float, optional
        The initial position paired with it (m values, units of y, e.g. the plan's
        initial position); by default none, and :func:`flatnr.simulate` then needs the
        initial flat output (``px0, py0``).

    Returns
    -------
    Reference
        With m components. For python-control's polynomial bases (``PolyFamily``,
        ``BezierFamily``) it comes from sympy expressions in :data:`flatnr.t`
        (:meth:`flatnr.Reference.from_expressions`: exact derivatives, compiled by the Euler
        core); for a ``BSplineFamily`` from scipy B-splines, for any other basis from
        its ``eval_deriv`` (:meth:`flatnr.Reference.from_callable`). Time is the plan's: r(t)
        at the plan's times (``initial_time`` of ``point_to_point`` is its t = 0 only
        when it is 0); outside them the basis is extrapolated, so a run of
        :func:`flatnr.simulate` should end by the plan's final time minus T, the
        horizon r(t+T) looks ahead.

    Raises
    ------
    ParameterError
        ``trajectory`` not a ``SystemTrajectory`` with coefficients, a ``name`` that is
        not a non-empty string, or a bad ``start``.
    """
    from control.flatsys import SystemTrajectory

    if not isinstance(trajectory, SystemTrajectory) or not trajectory.coeffs:
        raise ParameterError("trajectory", f"give a control.flatsys.SystemTrajectory with "
                                           f"coefficients (from point_to_point or "
                                           f"solve_flat_optimal), got {trajectory!r}")
    name = _checked_name(name)
    basis = trajectory.basis
    coefficients = [np.asarray(c, dtype=float) for c in trajectory.coeffs]
    variables = [None if basis.nvars is None else i for i in range(len(coefficients))]
    if name is None:
        name = f"{getattr(trajectory.system, 'name', 'flat system')} trajectory"
    expressions = [_polynomial(basis, c) for c in coefficients]
    if all(expression is not None for expression in expressions):
        return Reference.from_expressions(expressions, name=name, start=start)
    components = [_evaluator(basis, c, var) for c, var in zip(coefficients, variables,
                                                              strict=True)]

    def function(time, order):
        return [[component(time, k) for component in components] for k in range(order + 1)]

    return Reference.from_callable(function, len(components), name=name, start=start)
