"""The limits of the flat chain under NR: accuracy on a sinusoid, and the Euler step (§III-A, §V).

Under the "flat" controller each coordinate of the flat output obeys the order-k chain
whose characteristic polynomial is eq. (Palpha) with m = 1,

    P_α(s) = s^(k+2) + c S_T(s),   c = α (k+1)! / T^(k+1),   S_T(s) = Σ_{i<=k+1} (sT)^i / i!,

driven by r(t+T). Two of its limits bound what a sweep of α and T can show:

* accuracy: the steady error amplitudes on a sinusoid of frequency ω, exactly
  (:func:`steady_errors`) and to leading order in ωT (:func:`leading_order_errors`); the two
  parts of the tracking error cancel at :func:`cancellation_alpha`, and as α → ∞ it tends to
  :func:`accuracy_floor`;
* the forward-Euler step dt of §V: the spectral radius of the Euler map ``I + dt M`` of the
  augmented matrix M of eq. (augmented_state_evolution) (:func:`euler_spectral_radius`), the
  closed-form α at which a root of P_α reaches s = -2/dt (:func:`euler_limit`), and the interval
  of α on which the Euler map is stable (:func:`euler_stable_interval`).

Written by hand: python-control discretises one loop at a time (``control.c2d``) and gives
its frequency response, but no maintained library has these closed forms in α and T or the
stable interval of α of a discretised loop.
"""

import math

import numpy as np
import scipy.optimize

from ..errors import ParameterError
from .linear import augmented_matrix, trivial_system


def _order(k):
    """``k`` as an int; ParameterError unless it is an integer >= 0."""
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 0:
        raise ParameterError("k", f"must be an integer >= 0 (the flat output's derivative "
                                  f"order: 0 for the unicycle, 1 for the bicycle), got {k!r}")
    return int(k)


def _positive(name, value, fix):
    """``value`` as a float array; ParameterError unless every entry is finite and > 0."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, f"must be a number or an array of numbers, got {value!r} "
                                   f"({fix})") from None
    if array.size == 0 or not np.all(np.isfinite(array) & (array > 0)):
        raise ParameterError(name, f"must be finite and > 0, got {value!r} ({fix})")
    return array


def _step(dt, T):
    """``dt`` as a float; ParameterError unless 0 < dt < every horizon in ``T``."""
    dt = float(_positive("dt", dt, "the Euler step in seconds; the paper takes 1e-3"))
    if dt >= np.min(T):
        raise ParameterError("dt", f"dt = {dt} must be smaller than the prediction horizon "
                                   f"T = {np.min(T)}; reduce dt or take a longer T")
    return dt


def _result(value):
    """A 0-d array as a float; arrays unchanged."""
    return float(value) if np.ndim(value) == 0 else value


def _series(k, x):
    """Σ_{i=0}^{k+1} x^i / i!: the Taylor predictor's truncation of e^x."""
    return sum(x**i / math.factorial(i) for i in range(k + 2))


def _alpha_at_root(k, root, T):
    """The α at which ``root`` is a root of P_α(s) of eq. (Palpha), m = 1 (real or complex)."""
    return -root ** (k + 2) * T ** (k + 1) / (math.factorial(k + 1) * _series(k, root * T))


def _sinusoid_arguments(k, alpha, T, omega):
    """The checked chain order, speedup, horizon and frequency."""
    return (_order(k), _positive("alpha", alpha, "the speedup; the paper takes 100 and 30"),
            _positive("T", T, "the prediction horizon in seconds; the paper takes 0.02 and 0.8"),
            _positive("omega", omega, "the reference's angular frequency in rad/s"))


def steady_errors(k, alpha, T, omega):
    """Steady error amplitudes of the order-k chain tracking a sinusoid, per unit amplitude.

    The chain of eq. (Palpha) (m = 1) driven by r(t+T) has the transfer function
    ``H(s) = c e^{sT} / (s^(k+2) + c S_T(s))`` from r to p. The tracking error and the
    prediction error of Proposition 3 are

        (R - P)/R = 1 - H(s),    (R e^{sT} - S_T P)/R = e^{sT} s^(k+2) / (s^(k+2) + c S_T(s)),

    evaluated at s = iω. They are the steady state only where P_α is Hurwitz, that is for
    α above :func:`flatnr.alpha_threshold`.

    Parameters
    ----------
    k : int
        Derivative order of the flat chain (k + 2 integrators; 0 for the unicycle, 1 for
        the bicycle).
    alpha : float or array_like
        Speedup α > 0 [1/s].
    T : float or array_like
        Prediction horizon T > 0 [s].
    omega : float or array_like
        Angular frequency ω > 0 of the reference [rad/s].

    ``alpha``, ``T`` and ``omega`` broadcast together.

    Returns
    -------
    tracking, prediction : float or numpy.ndarray
        ‖1 - H(iω)‖ and ‖e^{iωT} - S_T(iω) H(iω)‖, dimensionless (multiply by the
        reference's amplitude for metres); floats for scalar input, else arrays of the
        broadcast shape.

    Raises
    ------
    ParameterError
        If ``k`` is not an integer >= 0, or an entry of ``alpha``, ``T`` or ``omega`` is not
        finite and positive.
    """
    k, alpha, T, omega = _sinusoid_arguments(k, alpha, T, omega)
    s = 1j * omega
    gain = alpha * math.factorial(k + 1) / T ** (k + 1)
    denominator = s ** (k + 2) + gain * _series(k, s * T)
    tracking = np.abs(1 - gain * np.exp(s * T) / denominator)
    prediction = np.abs(np.exp(s * T) * s ** (k + 2) / denominator)
    return _result(tracking), _result(prediction)


def leading_order_errors(k, alpha, T, omega):
    """The leading order of :func:`steady_errors` for ωT << 1 and c = α (k+1)!/T^(k+1) large.

        ``|r - p| ≈ ω^(k+2) T^(k+1)/(k+1)! · |1/α - T/(k+2)|``,
        ``|r - ŷ| ≈ ω^(k+2) T^(k+1)/(k+1)! · 1/α``.

    The prediction error falls like 1/α (Proposition 3 with a rate); the tracking error is
    the prediction error minus the Taylor predictor's bias, which does not depend on α.

    Parameters
    ----------
    k, alpha, T, omega
        As in :func:`steady_errors` (they broadcast together).

    Returns
    -------
    tracking, prediction : float or numpy.ndarray
        The two approximations per unit amplitude (dimensionless), of the broadcast shape.

    Raises
    ------
    ParameterError
        As :func:`steady_errors`.
    """
    k, alpha, T, omega = _sinusoid_arguments(k, alpha, T, omega)
    scale = omega ** (k + 2) * T ** (k + 1) / math.factorial(k + 1)
    return _result(scale * np.abs(1 / alpha - T / (k + 2))), _result(scale / alpha)


def cancellation_alpha(k, T):
    """The speedup α_c = (k+2)/T at which the leading-order tracking error vanishes.

    There the prediction error and the predictor's bias of :func:`leading_order_errors`
    cancel, for every frequency with ωT << 1.

    Parameters
    ----------
    k : int
        Derivative order of the flat chain (>= 0).
    T : float or array_like
        Prediction horizon T > 0 [s].

    Returns
    -------
    float or numpy.ndarray
        α_c [1/s], of the shape of ``T``.

    Raises
    ------
    ParameterError
        If ``k`` is not an integer >= 0 or an entry of ``T`` is not finite and positive.
    """
    k = _order(k)
    T = _positive("T", T, "the prediction horizon in seconds; the paper takes 0.02 and 0.8")
    return _result((k + 2) / T)


def accuracy_floor(k, T, omega):
    """The α → ∞ limit (ωT)^(k+2)/(k+2)! of the tracking error on a sinusoid, per unit amplitude.

    It is the bias of the Taylor predictor S_T, the error of truncating e^{iωT} after the
    (k+1)-th power; only a shorter horizon T lowers it.

    Parameters
    ----------
    k, T, omega
        As in :func:`steady_errors` (``T`` and ``omega`` broadcast together).

    Returns
    -------
    float or numpy.ndarray
        The floor (dimensionless; times the amplitude for metres), of the broadcast shape.

    Raises
    ------
    ParameterError
        If ``k`` is not an integer >= 0 or an entry of ``T`` or ``omega`` is not finite and
        positive.
    """
    k = _order(k)
    T = _positive("T", T, "the prediction horizon in seconds; the paper takes 0.02 and 0.8")
    omega = _positive("omega", omega, "the reference's angular frequency in rad/s")
    return _result((omega * T) ** (k + 2) / math.factorial(k + 2))


def euler_spectral_radius(k, alpha, T, dt):
    """Spectral radius of the forward-Euler map ``I + dt M`` of the order-k chain under NR.

    M is the augmented matrix of eq. (augmented_state_evolution) for the trivial chain of
    eq. (trivial_system_dynamics) with m = 1 (:func:`flatnr.augmented_matrix`); Euler steps
    ``[x; u] ← (I + dt M) [x; u]`` stay bounded for every start when the radius is below 1.
    Larger m repeats the same eigenvalues.

    Parameters
    ----------
    k : int
        Derivative order of the flat chain (>= 0).
    alpha : float
        Speedup α > 0 [1/s].
    T : float
        Prediction horizon T > 0 [s].
    dt : float
        Euler step, 0 < dt < T [s].

    Returns
    -------
    float
        ``max |eig(I + dt M)|`` (dimensionless).

    Raises
    ------
    ParameterError
        If ``k`` is not an integer >= 0, ``alpha`` or ``T`` is not one finite positive number,
        or ``dt`` is not in (0, T).
    """
    k = _order(k)
    alpha = _positive("alpha", alpha, "the speedup; the paper takes 100 and 30")
    T = _positive("T", T, "the prediction horizon in seconds; the paper takes 0.02 and 0.8")
    for name, value in (("alpha", alpha), ("T", T)):
        if value.ndim:
            raise ParameterError(name, "must be a number (one matrix per call)")
    dt = _step(dt, T)
    M = augmented_matrix(*trivial_system(1, k), float(alpha), float(T))
    return float(np.abs(np.linalg.eigvals(np.eye(len(M)) + dt * M)).max())


def euler_limit(k, T, dt):
    """The α at which a root of P_α(s) (eq. Palpha) reaches s = -2/dt, in closed form.

        α_E(T) = -(-2/dt)^(k+2) T^(k+1) / ((k+1)! S_T(-2/dt)),

    that is 4/(dt (2 - dt/T)) for k = 0 and 4/(dt (2 - 2 dt/T + dt²/T²)) for k = 1.
    Forward Euler multiplies a mode e^{st} by 1 + s dt per step, which leaves the unit disc
    through -1 there. For large α the fast root s ≈ -α is the first to leave, and α_E is
    the upper end of :func:`euler_stable_interval` (checked for k <= 3 in the tests).

    Parameters
    ----------
    k : int
        Derivative order of the flat chain (>= 0).
    T : float or array_like
        Prediction horizon [s], every entry larger than ``dt``.
    dt : float
        Euler step > 0 [s].

    Returns
    -------
    float or numpy.ndarray
        α_E [1/s], of the shape of ``T``.

    Raises
    ------
    ParameterError
        If ``k`` is not an integer >= 0, an entry of ``T`` is not finite and positive, or
        ``dt`` is not in (0, min T).
    """
    k = _order(k)
    T = _positive("T", T, "the prediction horizon in seconds; the paper takes 0.02 and 0.8")
    dt = _step(dt, T)
    return _result(_alpha_at_root(k, -2.0 / dt, T))


def euler_stable_interval(k, T, dt):
    """The interval of α on which the forward-Euler map of the order-k chain is stable.

    A root of P_α crosses the boundary ``|1 + s dt| = 1`` of Euler stability where
    s = (e^{iθ} - 1)/dt and α = -s^(k+2) T^(k+1) / ((k+1)! S_T(s)) is real and positive.
    The crossings are found on θ ∈ (0, π] (Brent's method on the sign changes of Im α(θ);
    θ = π is :func:`euler_limit`), and each interval between them is classified by
    :func:`euler_spectral_radius` at one point inside it.

    Parameters
    ----------
    k : int
        Derivative order of the flat chain (>= 0).
    T : float
        Prediction horizon [s], larger than ``dt``.
    dt : float
        Euler step > 0 [s].

    Returns
    -------
    low, high : float
        The Euler map is stable for ``low < alpha < high`` [1/s] and unstable outside.
        ``low`` is 0 when every small α is stable (k = 0) and above
        :func:`flatnr.alpha_threshold` otherwise.

    Raises
    ------
    ParameterError
        If ``k`` is not an integer >= 0, ``T`` is not one finite positive number, ``dt`` is
        not in (0, T), or the Euler map is stable for no α at this ``T`` and ``dt``.
    ArithmeticError
        If the stable α form more than one interval (not met for k <= 3).
    """
    k = _order(k)
    T = _positive("T", T, "the prediction horizon in seconds; the paper takes 0.02 and 0.8")
    if T.ndim:
        raise ParameterError("T", "must be a number (one interval per call)")
    T = float(T)
    dt = _step(dt, T)

    def alpha_on_circle(theta):
        return _alpha_at_root(k, np.expm1(1j * theta) / dt, T)

    # geometric in θ: the crossing near the imaginary axis sits at θ ~ dt/T
    theta = np.geomspace(1e-4 * dt / T, np.pi, 8193)[:-1]
    imaginary = alpha_on_circle(theta).imag
    crossings = {_result(_alpha_at_root(k, -2.0 / dt, T))}
    for i in np.flatnonzero(np.sign(imaginary[:-1]) * np.sign(imaginary[1:]) < 0):
        root = scipy.optimize.brentq(lambda x: alpha_on_circle(x).imag, theta[i], theta[i + 1],
                                     xtol=1e-15, rtol=4 * np.finfo(float).eps)
        value = alpha_on_circle(root)
        if np.isfinite(value) and value.real > 0 and abs(value.imag) <= 1e-8 * abs(value):
            crossings.add(float(value.real))
    distinct = []
    for value in sorted(crossings):
        if not distinct or value > distinct[-1] * (1 + 1e-9):
            distinct.append(value)
    edges = [0.0, *distinct, math.inf]
    stable = []
    for low, high in zip(edges[:-1], edges[1:], strict=True):
        inside = 2 * low if math.isinf(high) else (high / 2 if low == 0 else math.sqrt(low * high))
        if euler_spectral_radius(k, inside, T, dt) < 1:
            if stable and stable[-1][1] == low:
                stable[-1] = (stable[-1][0], high)
            else:
                stable.append((low, high))
    if not stable:
        raise ParameterError("T", f"the Euler map of the order-{k} chain is unstable for every "
                                  f"alpha at T = {T}, dt = {dt}; take a longer T or a smaller dt")
    if len(stable) > 1:
        raise ArithmeticError(f"the Euler map of the order-{k} chain is stable on several "
                              f"intervals of alpha at T = {T}, dt = {dt}: {stable}")
    return stable[0]
