"""The one error line of the command line: :class:`CommandLineError` and its texts."""

from ..errors import argument_message

POSITIONALS = ("model", "reference", "outdir")
"""Parameters that are positional arguments on the command line (named without ``--``)."""
LINE_BREAKS = "\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029"
"""The characters that str.splitlines breaks at: escaped in an error line."""


class CommandLineError(Exception):
    """A bad command line or a failed run: the text of the one error line."""


def parameter_message(error, options=None):
    """A :class:`flatnr.ParameterError` as ``argument --name: what is wrong``, the name as
    ``options`` gives it (``{"px0": "--initial px0"}``), else the option of the parameter
    (``t_final`` → ``--t-final``; a positional argument by its name)."""
    return argument_message(error, {name: name for name in POSITIONALS} | (options or {}))


def one_line(text):
    """``text`` with its line breaks escaped (``\\n``), so that it stays one line."""
    return "".join(c.encode("unicode_escape").decode() if c in LINE_BREAKS else c for c in text)
