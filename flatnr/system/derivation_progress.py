"""The derivation's time budget and its progress line (:mod:`flatnr.system.derivation`).

The budget is, in this order of precedence: the ``derivation_seconds=`` keyword of
:class:`flatnr.system.model.FlatModel` (or of the derivation's functions), the environment
variable ``FLATNR_DERIVATION_SECONDS``, :data:`DEFAULT_SECONDS`. On a terminal (standard
error a tty, nothing otherwise) one line shows the level reached and the unknowns left.
"""

import math
import os
import sys
import time

from ..errors import ParameterError

DEFAULT_SECONDS = 60.0
"""The derivation's budget [s] when neither the keyword nor the environment sets one."""
ENVIRONMENT = "FLATNR_DERIVATION_SECONDS"
"""The environment variable that sets the budget [s]."""
_REFRESH = 0.5
"""Seconds between two updates of the progress line."""


def _seconds(seconds):
    parameter = "derivation_seconds"
    if seconds is None:
        text = os.environ.get(ENVIRONMENT, "").strip()
        if not text:
            return DEFAULT_SECONDS
        parameter = ENVIRONMENT
        try:
            seconds = float(text)
        except ValueError:
            raise ParameterError(ENVIRONMENT, f"give a number of seconds, got {text!r}") from None
    if isinstance(seconds, bool) or not isinstance(seconds, int | float) \
            or not math.isfinite(seconds) or seconds <= 0:
        raise ParameterError(parameter, f"give the derivation's budget as a positive number of "
                                        f"seconds, got {seconds!r}")
    return float(seconds)


class Budget:
    """A deadline for one derivation, and the progress line on a terminal.

    Parameters
    ----------
    seconds : float, optional
        The budget [s], > 0; by default ``FLATNR_DERIVATION_SECONDS`` or
        :data:`DEFAULT_SECONDS`.
    name : str, optional
        The model's name, for the progress line and the message.
    stream : file, optional
        Where the progress line goes; by default standard error when it is a terminal.

    Raises
    ------
    ParameterError
        For a budget that is not a positive number of seconds.
    """

    def __init__(self, seconds=None, name=None, stream=None):
        self.seconds = _seconds(seconds)
        self.name = name
        if stream is None and sys.stderr is not None and sys.stderr.isatty():
            stream = sys.stderr
        self.stream = stream
        self.start = time.monotonic()
        self.level, self.left = 0, []
        self.shown, self.width = -math.inf, 0

    def report(self, level, left):
        """Record the level reached and the unknowns left (symbols); then :meth:`check`."""
        self.level, self.left = level, list(left)
        self.check()

    def check(self):
        """Refresh the progress line; refuse when the budget is spent.

        Raises
        ------
        ParameterError
            Naming ``parametrisation``: where the derivation stopped and how to go on.
        """
        elapsed = time.monotonic() - self.start
        if elapsed > self.seconds:
            self.close()
            names = ", ".join(s.name for s in self.left) or "none"
            raise ParameterError(
                "parametrisation",
                f"Φ{f' of the {self.name}' if self.name else ''} not derived within "
                f"{self.seconds:g} s: stopped at y^({self.level}) with {names} not determined; "
                f"give Φ by hand (parametrisation=), or allow more time (derivation_seconds=, "
                f"or the environment variable {ENVIRONMENT})")
        if self.stream is not None and elapsed - self.shown >= _REFRESH:
            self.shown = elapsed
            text = (f"deriving Φ{f' of the {self.name}' if self.name else ''}: level "
                    f"{self.level}, {len(self.left)} unknowns left "
                    f"({', '.join(s.name for s in self.left)}), {elapsed:.0f} s of "
                    f"{self.seconds:g} s")
            self.stream.write("\r" + text.ljust(self.width))
            self.stream.flush()
            self.width = len(text)

    def close(self):
        """Clear the progress line."""
        if self.stream is not None and self.width:
            self.stream.write("\r" + " " * self.width + "\r")
            self.stream.flush()
            self.width = 0
