"""The steady-state tracking error that the linear NR loop on the flat chain predicts (§V).

In flat coordinates the closed loop of a flat vehicle under the "flat" controller is
the linear NR loop of §II-A on the trivial chain y^(k+1) = ν (eq. trivial_system_dynamics),
one copy per flat-output component, driven by r(t+T). Its tracking error
r(t) - y(t) is the reference filtered by the error transfer function

    H(s) = 1 - e^{sT} G(s),   G(s) = C (sI - A)^{-1} B,

where (A, B, C) is the loop of eq. (augmented_state_evolution) with input r(t+T) and
output y. For the paper's forward-Euler runs, G is the loop discretised with forward
Euler (step dt), G(s) = C (e^{s dt} I - (I + dt A))^{-1} dt B.

The references of §V are sums of terms c t^j e^{λt} (a ramp and a sinusoid; a complex
exponential spiral). After the transient, the loop's response to t^j e^{λt} is
Σ_i binom(j, i) H^(i)(λ) t^(j-i) e^{λt}, so the steady-state error follows from the
Taylor coefficients of H at the exponents λ of the reference. This module reads the
terms off the reference's own sympy expressions (:func:`exponential_terms`), evaluates
the Taylor coefficients exactly as H of a Jordan block (:func:`error_transfer_coefficients`)
and sums the responses (:func:`steady_state_error`). No maintained library evaluates the
steady-state response of a loop to exponential-polynomial inputs, so this is written by hand.
"""

import math
from typing import NamedTuple

import numpy as np
import scipy.linalg
import sympy as sp

from ..errors import ParameterError, require_number
from ..symbols import t
from ..system.references import Reference
from .linear import LinearNR, trivial_system


class ExponentialTerm(NamedTuple):
    """One term ``coefficient · t^power · e^{exponent · t}`` of reference component ``component``.

    ``component`` is 0-based; ``coefficient`` and ``exponent`` [1/s] are complex.
    """

    component: int
    coefficient: complex
    power: int
    exponent: complex


def _chain_loop(k, alpha, T, dt):
    """(A, B, C) of the chain loop with input r(t+T) and output y; with ``dt``, the
    forward-Euler map (I + dt A, dt B, C). ParameterError when the loop is unstable."""
    if not (isinstance(k, int | np.integer) and k >= 0):
        raise ParameterError("k", f"must be an integer >= 0 (the order of the flat chain), "
                                  f"got {k!r}")
    alpha = require_number("alpha", alpha, "the speedup must be positive")
    T = require_number("T", T, "the prediction horizon must be positive")
    nr = LinearNR(*trivial_system(1, int(k)), alpha, T)
    A = nr.augmented_matrix()
    B = np.zeros((len(A), 1))
    B[-1, 0] = alpha / nr.input_gain[0, 0]              # u' = α G^{-1} (r(t+T) - ŷ)
    C = np.zeros((1, len(A)))
    C[0, 0] = 1.0
    poles = np.linalg.eigvals(A)
    if dt is None:
        if poles.real.max() >= 0:
            raise ParameterError("alpha", f"the loop of the order-{k} chain with alpha = {alpha}, "
                                          f"T = {T} is not stable (pole "
                                          f"{poles[np.argmax(poles.real)]:.4g}), so it has no "
                                          f"steady state; take alpha above "
                                          f"flatnr.alpha_threshold(k, T)")
        return A, B, C
    dt = require_number("dt", dt, "the Euler step must be positive, or None for continuous time")
    A_euler = np.eye(len(A)) + dt * A
    radius = np.abs(np.linalg.eigvals(A_euler)).max()
    if radius >= 1:
        raise ParameterError("dt", f"forward Euler with dt = {dt} makes the loop unstable "
                                   f"(spectral radius {radius:.6g} >= 1); reduce dt")
    return A_euler, dt * B, C


def error_transfer_coefficients(s, order, k, alpha, T, dt=None):
    """Taylor coefficients ``[H(s), H'(s), H''(s)/2!, …, H^(order)(s)/order!]`` of the error
    transfer function of the linear NR loop on the order-k flat chain.

    Parameters
    ----------
    s : complex
        The point [1/s].
    order : int
        Highest derivative, >= 0.
    k : int
        Order of the flat chain y^(k+1) = ν (eq. trivial_system_dynamics): 0 for the
        unicycle, 1 for the bicycle.
    alpha : float
        Speedup α > 0 [-]; the loop must be stable (α above :func:`flatnr.alpha_threshold`).
    T : float
        Prediction horizon [s], > 0.
    dt : float or None
        None: the continuous loop. A step [s]: the loop discretised with forward Euler,
        evaluated at e^{s dt} (the paper's scheme, §V).

    Returns
    -------
    numpy.ndarray
        Complex, shape ``(order + 1,)``.

    Raises
    ------
    flatnr.ParameterError
        For a bad argument, or a loop that is unstable (continuous) or made unstable by
        forward Euler.

    Notes
    -----
    For analytic f, f(λI + N) with N the nilpotent shift of size q is the upper-triangular
    Toeplitz matrix of f^(i)(λ)/i!. The coefficients are the first row of H evaluated at
    that Jordan block, exact up to the rounding of one linear solve of size q(k+2).
    """
    if not (isinstance(order, int | np.integer) and order >= 0):
        raise ParameterError("order", f"must be an integer >= 0, got {order!r}")
    try:
        s = complex(s)
    except (TypeError, ValueError):
        raise ParameterError("s", f"must be a complex number, got {s!r}") from None
    if not (math.isfinite(s.real) and math.isfinite(s.imag)):
        raise ParameterError("s", f"must be finite, got {s!r}")
    A, B, C = _chain_loop(k, alpha, T, dt)
    T = float(T)
    q = int(order) + 1
    jordan = s * np.eye(q) + np.eye(q, k=1)
    variable = jordan if dt is None else scipy.linalg.expm(jordan * float(dt))
    n = len(A)
    system = np.kron(variable, np.eye(n)) - np.kron(np.eye(q), A)
    G = np.kron(np.eye(q), C) @ np.linalg.solve(system, np.kron(np.eye(q), B))
    H = np.eye(q) - scipy.linalg.expm(jordan * T) @ G
    return H[0].astype(complex)


def error_transfer(s, k, alpha, T, dt=None):
    """The error transfer function H(s) = 1 - e^{sT} G(s) of the linear NR loop on the
    order-k flat chain, from r to r - y (one flat-output component).

    Parameters
    ----------
    s : complex or array_like of complex
        Points [1/s], any shape.
    k, alpha, T, dt
        As in :func:`error_transfer_coefficients`.

    Returns
    -------
    numpy.ndarray
        Complex, the shape of ``s``.

    Raises
    ------
    flatnr.ParameterError
        As in :func:`error_transfer_coefficients`.
    """
    points = np.asarray(s, dtype=complex)
    if not np.all(np.isfinite(points)):
        raise ParameterError("s", "must be finite complex numbers")
    A, B, C = _chain_loop(k, alpha, T, dt)
    flat = points.ravel()
    variable = flat if dt is None else np.exp(flat * float(dt))
    n = len(A)
    systems = variable[:, None, None] * np.eye(n) - A
    G = (C @ np.linalg.solve(systems, np.broadcast_to(B, (len(flat), n, 1))))[:, 0, 0]
    return (1 - np.exp(flat * float(T)) * G).reshape(points.shape)


def exponential_terms(reference):
    """The reference as a sum of terms c t^j e^{λt}, read off its sympy expressions.

    Parameters
    ----------
    reference : flatnr.Reference
        Built with :meth:`flatnr.Reference.from_expressions`; each component must be a
        finite sum of products of constants, non-negative integer powers of t, and
        sin, cos, sinh, cosh or exp of affine functions of t (the sine and the spiral of
        §V are).

    Returns
    -------
    list of ExponentialTerm
        Terms with equal component, power and exponent are merged; conjugate pairs make
        the sum real.

    Raises
    ------
    flatnr.ParameterError
        When the reference has no sympy expressions or a component is not of this form.
    """
    if not isinstance(reference, Reference):
        raise ParameterError("reference", f"must be a flatnr.Reference, got {reference!r}")
    if reference.expressions is None:
        raise ParameterError("reference", f"{reference.name!r} has no sympy expressions; "
                                          f"build it with Reference.from_expressions")
    terms = {}
    for component, expression in enumerate(reference.expressions):
        expanded = sp.expand(sp.expand(expression.rewrite(sp.exp)), power_exp=True)
        for term in sp.Add.make_args(expanded):
            coefficient, power, exponent = sp.Integer(1), 0, sp.Integer(0)
            for factor in sp.Mul.make_args(term):
                if not factor.has(t):
                    coefficient *= factor
                elif factor == t:
                    power += 1
                elif factor.is_Pow and factor.base == t and factor.exp.is_Integer \
                        and factor.exp > 0:
                    power += int(factor.exp)
                elif isinstance(factor, sp.exp) and factor.args[0].is_polynomial(t) \
                        and sp.Poly(factor.args[0], t).degree() <= 1:
                    argument = sp.Poly(factor.args[0], t)
                    exponent += argument.coeff_monomial(t)
                    coefficient *= sp.exp(argument.coeff_monomial(1))
                else:
                    raise ParameterError("reference", f"component {component} of "
                                                      f"{reference.name!r} has the factor "
                                                      f"{factor}, not a power of t or the "
                                                      f"exponential of an affine function of "
                                                      f"t; give a sum of t^j e^(λt) terms")
            key = (component, power, exponent)
            terms[key] = terms.get(key, 0) + coefficient
    merged = [ExponentialTerm(component, complex(sp.N(coefficient, 20)), power,
                              complex(sp.N(exponent, 20)))
              for (component, power, exponent), coefficient in terms.items()]
    return [term for term in merged if term.coefficient != 0]


def steady_state_error(reference, times, k, alpha, T, dt=None):
    """The tracking error r(t) - y(t) of the linear NR loop on the flat chain, after the
    transient, for a reference that is a sum of terms c t^j e^{λt}.

    Parameters
    ----------
    reference : flatnr.Reference
        As in :func:`exponential_terms`; r has m components [m].
    times : array_like of float
        Times t [s], shape (N,) (any 1-D shape); with ``dt``, the prediction holds at
        the Euler grid t_n = n dt.
    k, alpha, T, dt
        As in :func:`error_transfer_coefficients`.

    Returns
    -------
    numpy.ndarray
        Shape ``(m, N)`` [m]: the particular solution of the loop driven by r(t+T),
        which every run of the loop approaches once its transient (the decaying
        e^{pole·t} terms) has died out.

    Raises
    ------
    flatnr.ParameterError
        As in :func:`exponential_terms` and :func:`error_transfer_coefficients`, and when
        a term decays at least as fast as the loop's slowest pole (then the transient does
        not die out relative to it).
    """
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or not np.all(np.isfinite(times)):
        raise ParameterError("times", "must be a 1-D array of finite times in seconds")
    A, _, _ = _chain_loop(k, alpha, T, dt)
    slowest = (np.linalg.eigvals(A).real.max() if dt is None
               else np.log(np.abs(np.linalg.eigvals(A)).max()) / float(dt))
    error = np.zeros((reference.m, len(times)), dtype=complex)
    for term in exponential_terms(reference):
        if term.exponent.real <= slowest:
            raise ParameterError("reference", f"the term e^({term.exponent:.4g} t) decays as "
                                              f"fast as the loop's slowest pole "
                                              f"(rate {slowest:.4g} 1/s), so there is no "
                                              f"steady state to predict; use a slower "
                                              f"reference")
        taylor = error_transfer_coefficients(term.exponent, term.power, k, alpha, T, dt)
        j = term.power
        response = sum(taylor[i] * math.factorial(j) / math.factorial(j - i)
                       * times ** (j - i) for i in range(j + 1))
        error[term.component] += term.coefficient * response * np.exp(term.exponent * times)
    return error.real


def predicted_error(reference, times, k, alpha, T, dt=None):
    """‖r(t) - y(t)‖ of the linear NR loop on the flat chain after the transient.

    Parameters
    ----------
    reference, times, k, alpha, T, dt
        As in :func:`steady_state_error`.

    Returns
    -------
    numpy.ndarray
        Shape (N,) [m]: the norm over the components of :func:`steady_state_error`, which
        the tracking error ``Simulation.error`` of a flat vehicle under the "flat"
        controller approaches after its transient (§V).

    Raises
    ------
    flatnr.ParameterError
        As in :func:`steady_state_error`.
    """
    return np.linalg.norm(steady_state_error(reference, times, k, alpha, T, dt), axis=0)
