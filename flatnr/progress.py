"""Progress reporting on a terminal: a bar on stderr that redraws itself in place, with the
time elapsed and an estimate of the time left (:class:`ProgressBar`).

Only a terminal gets the bar: a file or a pipe gets just the result or the one error line.
"""

import sys
import time


def duration(seconds):
    """``seconds`` as a short text: ``42 s``, ``3 min 05 s``, ``1 h 02 min``."""
    seconds = max(0, round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    if seconds < 3600:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"


class ProgressBar:
    """``bar(done, total, name)`` draws ``[####....] done/total name, 12 s, ~2 min left``
    over the previous one on stderr (on a terminal only).

    The estimate of the time left is the time so far scaled by the work left: with
    ``expected`` (the expected seconds of each of the ``total`` items, in order) by the
    expected seconds left over those done, else by the count of items left. The clock
    starts when the bar is made.

    Parameters
    ----------
    expected : sequence of float, optional
        The expected duration of each item [s] (only their ratios matter).
    width : int
        The bar's width in characters.
    """

    def __init__(self, expected=None, width=30):
        self.expected = None if expected is None else [float(x) for x in expected]
        self.width = width
        self.start = time.monotonic()
        self.drawn = 0

    def left(self, done, total, elapsed):
        """The estimated seconds left after ``done`` of ``total`` items took ``elapsed``
        seconds (None before the first)."""
        if done <= 0:
            return None
        if self.expected is not None and len(self.expected) == total:
            finished = sum(self.expected[:done])
            if finished > 0:
                return elapsed * sum(self.expected[done:]) / finished
        return elapsed * (total - done) / done

    def __call__(self, done, total, name):
        if not sys.stderr.isatty():
            return
        filled = round(self.width * done / total)
        elapsed = time.monotonic() - self.start
        left = self.left(done, total, elapsed)
        timing = (f"{duration(elapsed)}" if done >= total or left is None else
                  f"{duration(elapsed)}, ~{duration(left)} left")
        line = f"[{'#' * filled}{'.' * (self.width - filled)}] {done}/{total} {name}, {timing}"
        sys.stderr.write("\r" + line.ljust(self.drawn) + ("\n" if done == total else ""))
        sys.stderr.flush()
        self.drawn = len(line)


def progress_bar(done, total, name, width=30):
    """Draw ``[####....] done/total name`` over the previous one on stderr (a terminal
    only), without a time estimate (:class:`ProgressBar` has one)."""
    if not sys.stderr.isatty():
        return
    filled = round(width * done / total)
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {name:<60}"
                     + ("\n" if done == total else ""))
    sys.stderr.flush()
