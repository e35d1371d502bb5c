"""Writing output files all or none, and checking their paths before the work that fills
them.

:func:`write_files` is the one writer of flatnr's results (the command line's CSV and
figure, the paper's figures, the benchmark table, the comparison's recording): each file
goes to a temporary file beside it, and only when every one is written are they renamed
into place; a failure anywhere removes the temporary files and the files already renamed.
:func:`check_file` and :func:`check_directory` refuse, with a :class:`flatnr.ParameterError`
naming the parameter, a path that could not be written, before minutes of work.
"""

import contextlib
import os
import tempfile
from pathlib import Path

from .errors import ParameterError

PREFIX = ".flatnr-"
"""The start of the name of a temporary file (hidden, in the directory of its target)."""


class OutputError(OSError):
    """Writing an output file failed (the file system, or the writer itself).

    Attributes
    ----------
    path : pathlib.Path
        The file that could not be written.
    reason : str
        What went wrong (the system's text for an OSError, else the error's type and text).
    """

    def __init__(self, path, reason, errno=None):
        super().__init__(errno, f"cannot write {str(path)!r}: {reason}")
        self.path = Path(path)
        self.reason = reason


def _remove(paths):
    for path in paths:
        try:
            os.unlink(path)
        except OSError:
            pass


def write_files(files):
    """Write every file of ``files``, pairs ``(path, write)`` (a mapping or an iterable,
    read lazily), all or none.

    ``write(stream)`` fills a binary stream. Each file is written to a temporary file in
    its path's directory as its pair comes; when all are written, each is renamed onto its
    path (a failed rename removes the files already renamed). The files get the mode of a
    new file (0666 less the umask), not the temporary file's 0600.

    Returns
    -------
    list of pathlib.Path
        The paths written, in order.

    Raises
    ------
    OutputError
        For any failure while writing or renaming (an OSError naming the file); nothing
        of the files is left behind. An interrupt (KeyboardInterrupt) is raised as it is,
        after the same clean-up.
    """
    umask = os.umask(0)
    os.umask(umask)
    temporaries, renamed, paths = [], [], []
    path = None
    try:
        for path, write in (files.items() if hasattr(files, "items") else files):
            path = Path(path)
            handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=PREFIX, suffix=".tmp")
            temporaries.append(temporary)
            paths.append(path)
            with os.fdopen(handle, "wb") as stream:
                write(stream)
            os.chmod(temporary, 0o666 & ~umask)
        for path, temporary in zip(paths, list(temporaries), strict=True):
            os.replace(temporary, path)
            renamed.append(path)
            temporaries.remove(temporary)
    except BaseException as error:
        _remove([*temporaries, *renamed])
        if not isinstance(error, Exception):
            raise
        if isinstance(error, OSError):
            raise OutputError(path, error.strerror or str(error), error.errno) from error
        raise OutputError(path, f"{type(error).__name__}: {error}") from error
    return paths


def check_file(parameter, text):
    """The path ``text`` as an absolute Path, if a file can be written there: its directory
    exists and is writable, and it is neither a directory nor a special file (a name too
    long for the file system fails here too).

    Raises
    ------
    ParameterError
        Naming ``parameter``, with what to give instead.
    """
    if not text:
        raise ParameterError(parameter, "give a file name, not an empty one")
    with _file_system(parameter, text):
        path = Path(os.path.realpath(text))
        parent = path.parent
        if path.is_dir():
            raise ParameterError(parameter, f"{text!r} is a directory; give a file name")
        if path.exists() and not path.is_file():
            raise ParameterError(parameter, f"{text!r} exists and is not a regular file; give "
                                            f"a file name")
        if not parent.is_dir():
            raise ParameterError(parameter, f"cannot write {text!r}: the directory "
                                            f"{str(parent)!r} does not exist; create it first")
        _check_writable(parameter, parent, text)
    return path


def check_directory(parameter, text):
    """The directory ``text`` as an absolute Path, if it is one or can be made one (its
    nearest existing ancestor is a writable directory).

    Raises
    ------
    ParameterError
        Naming ``parameter``, with what is wrong.
    """
    if not str(text):
        raise ParameterError(parameter, "give a directory, not an empty name")
    with _file_system(parameter, text):
        path = Path(os.path.realpath(text))
        existing = next(p for p in (path, *path.parents) if p.exists())
        if not existing.is_dir():
            raise ParameterError(parameter, f"{str(existing)!r} is not a directory")
        _check_writable(parameter, existing, text)
    return path


@contextlib.contextmanager
def _file_system(parameter, text):
    """Turn a failed look-up of the file system (a name too long, a NUL byte) into a
    ParameterError naming ``parameter``."""
    try:
        yield
    except ParameterError:
        raise
    except (OSError, ValueError) as error:
        raise ParameterError(parameter, f"cannot write {str(text)!r}: "
                                        f"{getattr(error, 'strerror', None) or error}") from None


def _check_writable(parameter, directory, text):
    if not os.access(directory, os.W_OK | os.X_OK):
        raise ParameterError(parameter, f"cannot write {str(text)!r}: the directory "
                                        f"{str(directory)!r} is not writable")
