"""The delay margin of the NR loop on the trivial chain (§III-A) under an actuation delay τ.

The chain of order k (:func:`flatnr.trivial_system`, one flat output: the m
outputs are m identical decoupled copies, so m does not change the margin) under the NR
law u̇ = K_x x + K_u u (:class:`flatnr.theory.linear.LinearNR`, u = ν = y^(k+1)) has, with a
delay τ in one channel, the characteristic quasi-polynomial

    P(s) + Q(s) e^{-sτ},

with d(s) = det(sI - A) = s^(k+1) and n(s)/d(s) = K_x (sI - A)^{-1} B:

* ``channel="input"``: the plant receives u(t - τ) (ẋ = A x + B u(t-τ)):
  P = d (s - K_u) = s^(k+1) (s + α), Q = -n;
* ``channel="rate"``: the whole law acts on a τ-old state (u̇(t) = K_x x(t-τ) + K_u u(t-τ),
  i.e. y^(k+2)(t) = α (k+1)!/T^(k+1) e(t - τ)): P = s d = s^(k+2), Q = -(K_u d + n).

In both, P + Q is P_α of eq. (Palpha) (τ = 0). Both are retarded (deg Q < deg P), so the
roots move continuously with τ and cross the imaginary axis only at s = ±iω with
‖P(iω)‖ = ‖Q(iω)‖ (the real roots ω² of the even polynomial P(s)P(-s) - Q(s)Q(-s) at
s = iω) and e^{-iωτ} = -P(iω)/Q(iω). The delay margin τ*(α, T) is the smallest such τ > 0:
the loop is exponentially stable for 0 <= τ < τ* (if it is at τ = 0) and has a root on the
imaginary axis at τ*.

Scaling: s = σ/T turns T^(k+2) (P(s) + Q(s) e^{-sτ}) into P̂(σ) + Q̂(σ) e^{-σ τ/T} with
coefficients in β = α T only, so τ*(α, T) = T θ*(α T), θ* = :func:`normalised_delay_margin`.

No maintained Python library computes delay margins of quasi-polynomials; this module is
written by hand on numpy's polynomial roots.
"""

import math

import numpy as np
import scipy.signal

from ..errors import ParameterError, require_count, require_number
from .linear import LinearNR, alpha_threshold, trivial_system

CHANNELS = ("input", "rate")
"""Where the delay acts: on the plant's input u = ν, or on the law's output u̇ = ν̇."""
HIGHEST_STABLE_ORDER = 3
"""Chains of a higher order k are Hurwitz for no α (:func:`flatnr.alpha_threshold` is inf),
so they have no delay margin; refused before any Routh table is built."""
HIGHEST_ORDER = 20
"""The quasi-polynomial and its crossings are computed up to this chain order (degree
k + 2): far beyond any stable chain, and before (k+1)! and the root finding grow without
bound."""
ROOT_TOLERANCE = 1e-9
"""Relative imaginary part below which a root ω² of ‖P(iω)‖² = ‖Q(iω)‖² counts as real."""


def _arguments(k, alpha, T, channel):
    k = require_count("k", k, "the chain order", minimum=0)
    if k > HIGHEST_ORDER:
        raise ParameterError("k", f"the chain order k = {k} is beyond {HIGHEST_ORDER}; chains "
                                  f"of order k > {HIGHEST_STABLE_ORDER} are stable for no alpha "
                                  f"(§III-A): give k <= {HIGHEST_ORDER}")
    alpha = require_number("alpha", alpha, "the speedup must be positive")
    T = require_number("T", T, "the prediction horizon [s] must be positive")
    if channel not in CHANNELS:
        raise ParameterError("channel", f"unknown channel {channel!r}; use one of "
                                        f"{', '.join(CHANNELS)}")
    return k, alpha, T


def quasi_polynomial(k, alpha, T, channel="input"):
    """``(P, Q)``: the coefficients (highest power first) of P(s) + Q(s) e^{-sτ}.

    Parameters
    ----------
    k : int
        The chain order (ỹ = [y … y^(k)], ν = y^(k+1)), >= 0.
    alpha : float
        The speedup α > 0.
    T : float
        The prediction horizon [s], > 0.
    channel : str
        "input" (the plant receives ν(t-τ)) or "rate" (ν̇(t) is the law at t-τ).

    Returns
    -------
    P, Q : numpy.ndarray, shapes (k+3,) and (k+1,) or (k+2,)

    Raises
    ------
    ParameterError
        For a bad k, alpha, T or channel.
    """
    k, alpha, T = _arguments(k, alpha, T, channel)
    A, B, C = trivial_system(1, k)
    law = LinearNR(A, B, C, alpha, T).augmented_matrix()[k + 1:]
    K_x, K_u = law[:, :k + 1], law[:, k + 1:]
    numerator, denominator = scipy.signal.ss2tf(np.asarray(A, dtype=float),
                                                np.asarray(B, dtype=float), K_x, [[0.0]])
    numerator = np.trim_zeros(numerator[0], "f")
    gain = float(K_u[0, 0])
    if channel == "input":
        return np.polymul(denominator, [1.0, -gain]), -numerator
    return np.polymul(denominator, [1.0, 0.0]), -np.polyadd(gain * denominator, numerator)


def _reflected(coefficients):
    """The coefficients of p(-s) from those of p(s) (highest power first)."""
    degree = len(coefficients) - 1
    return np.array([c * (-1) ** (degree - i) for i, c in enumerate(coefficients)])


def crossing_frequencies(k, alpha, T, channel="input"):
    """The frequencies ω > 0 [rad/s] with ‖P(iω)‖ = ‖Q(iω)‖, increasing.

    The real positive roots of E(ω²) = ‖P(iω)‖² - ‖Q(iω)‖², from the even polynomial
    P(s)P(-s) - Q(s)Q(-s) in u = s² = -ω².

    Returns
    -------
    numpy.ndarray, shape (number of crossings,)
    """
    P, Q = quasi_polynomial(k, alpha, T, channel)
    with np.errstate(all="ignore"):
        even = np.polysub(np.polymul(P, _reflected(P)), np.polymul(Q, _reflected(Q)))
    if not np.all(np.isfinite(even)):
        raise ParameterError("alpha", f"alpha = {alpha:g} with T = {T:g} s overflows the "
                                      f"polynomial |P(iω)|² - |Q(iω)|² in floating point; "
                                      f"give a smaller alpha T")
    in_u = even[::-2][::-1]
    in_u = np.trim_zeros(in_u, "f")
    roots = np.roots(in_u)
    real = roots[np.abs(roots.imag) <= ROOT_TOLERANCE * np.maximum(1.0, np.abs(roots))].real
    omegas = np.sqrt(-real[real < 0])
    return np.sort(omegas)


def crossing_delays(k, alpha, T, channel="input"):
    """``(ω, τ)`` pairs: at each crossing frequency ω, the smallest τ > 0 [s] with
    e^{-iωτ} = -P(iω)/Q(iω), where P + Q e^{-sτ} has the root iω.

    Returns
    -------
    omegas, delays : numpy.ndarray, shape (number of crossings,)
    """
    P, Q = quasi_polynomial(k, alpha, T, channel)
    omegas = crossing_frequencies(k, alpha, T, channel)
    phase = np.angle(-np.polyval(P, 1j * omegas) / np.polyval(Q, 1j * omegas))
    delays = np.mod(-phase, 2 * math.pi) / omegas
    return omegas, delays


def delay_margin(k, alpha, T, channel="input"):
    """The delay τ* [s] at which the loop P(s) + Q(s) e^{-sτ} loses stability.

    Parameters
    ----------
    k, alpha, T, channel
        See :func:`quasi_polynomial`.

    Returns
    -------
    float
        The smallest crossing delay; ``math.inf`` when there is no crossing (stable for
        every delay).

    Raises
    ------
    ParameterError
        For bad arguments, or when the loop is not stable without delay (α at or below
        :func:`flatnr.alpha_threshold`, or k >= 4).
    """
    k, alpha, T = _arguments(k, alpha, T, channel)
    threshold = math.inf if k > HIGHEST_STABLE_ORDER else alpha_threshold(k, T)
    if math.isinf(threshold):
        raise ParameterError("k", f"the chain of order k = {k} is not stable without delay for "
                                  f"any alpha (§III-A); there is no delay margin; use k <= "
                                  f"{HIGHEST_STABLE_ORDER}")
    if not alpha > threshold:
        raise ParameterError("alpha", f"the chain of order k = {k} is not stable without delay "
                                      f"at alpha = {alpha:g} (it is for alpha > {threshold:g} "
                                      f"when T = {T:g} s); there is no delay margin")
    _, delays = crossing_delays(k, alpha, T, channel)
    return float(delays.min()) if delays.size else math.inf


def normalised_delay_margin(k, alpha_T, channel="input"):
    """θ*(β) = τ*/T as a function of β = α T alone: :func:`delay_margin` at T = 1.

    ``delay_margin(k, alpha, T) == T * normalised_delay_margin(k, alpha * T)`` (see the
    module docstring).

    Raises
    ------
    ParameterError
        As :func:`delay_margin`; ``alpha_T`` when it is not a number > 0.
    """
    alpha_T = require_number("alpha_T", alpha_T, "the product α T [1] must be positive")
    return delay_margin(k, alpha_T, 1.0, channel)
