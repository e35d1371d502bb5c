"""Progress reporting on a terminal: a bar on stderr that redraws itself in place."""

import sys


def progress_bar(done, total, name, width=30):
    """Draw ``[####....] done/total name`` over the previous one on stderr (a terminal
    only: a file or pipe gets just the result or the one error line)."""
    if not sys.stderr.isatty():
        return
    filled = round(width * done / total)
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {name:<60}"
                     + ("\n" if done == total else ""))
    sys.stderr.flush()
