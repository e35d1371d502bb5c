"""The two errors flatnr raises, and the checks of numeric arguments that raise the first.

:class:`ParameterError` is the one error type for a bad argument, library-wide;
:class:`TrajectoryError` is a closed loop that failed while it ran.
"""

import math
import numbers

import numpy as np


class ParameterError(ValueError):
    """A bad argument: the message names the parameter and says how to fix it.

    Attributes
    ----------
    parameter : str
        The name of the offending argument (as the caller spelled it).
    """

    def __init__(self, parameter, message):
        super().__init__(f"{parameter}: {message}")
        self.parameter = parameter


class TrajectoryError(ArithmeticError):
    """The closed loop diverged, reached the singular set of ∂g/∂u_d, or could not be
    integrated.

    Attributes
    ----------
    time : float
        When it happened [s] (NaN when unknown).
    state : numpy.ndarray
        The last finite closed-loop state z before it happened.
    """

    def __init__(self, message, time, state):
        super().__init__(message)
        self.time = time
        self.state = state


def is_real(value):
    """Whether ``value`` is one real number: a Python, numpy or sympy int or float (a
    0-d numpy array of one too), not a boolean, a complex number or a sequence."""
    if isinstance(value, bool | np.bool_):
        return False
    if isinstance(value, np.ndarray):
        return value.ndim == 0 and value.dtype.kind in "iuf"
    return isinstance(value, numbers.Real)


def require_number(name, value, fix, *, positive=True):
    """``value`` as a float; ParameterError naming ``name`` when it is not a finite real
    number (:func:`is_real`; or not > 0 with ``positive``). Booleans are refused: ``True``
    is not 1 here."""
    if not is_real(value):
        raise ParameterError(name, f"must be a real number, got {value!r} ({fix})")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number) or (positive and number <= 0):
        raise ParameterError(name, f"must be a finite number{' > 0' if positive else ''}, "
                                   f"got {value!r} ({fix})")
    return number


def require_count(name, value, fix, *, minimum=1):
    """``value`` as an int >= ``minimum``; ParameterError naming ``name`` otherwise."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise ParameterError(name, f"must be a whole number >= {minimum}, got {value!r} ({fix})")
    if value < minimum:
        raise ParameterError(name, f"must be >= {minimum}, got {value} ({fix})")
    return int(value)


def option_name(parameter, options=None):
    """The command-line spelling of a library parameter: ``t_final`` → ``--t-final``, or
    the one ``options`` gives (``{"px0": "--initial px0", "model": "model"}``); a parameter
    naming several (``"t_final, dt"``) gives them joined by ``/``."""
    names = [name.strip() for name in str(parameter).split(",")]
    return "/".join((options or {}).get(name) or "--" + name.replace("_", "-")
                    for name in names)


def argument_message(error, options=None):
    """A :class:`ParameterError` as the one line of a command line,
    ``argument --name: what is wrong`` (the name by :func:`option_name`)."""
    text = str(error).removeprefix(f"{error.parameter}: ")
    return f"argument {option_name(error.parameter, options)}: {text}"
