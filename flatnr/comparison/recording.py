"""The recorded comparison the book reads: the rows of :func:`flatnr.comparison.study.compare`,
the machine and the date, the default gains, and the positions of the expensive runs
(:func:`write`, :func:`recorded`, :func:`recorded_positions`).
"""

import json
import os
import warnings
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..output import write_files
from .loop import CONTROL_PERIOD, FINE_STEP, json_value
from .tuning import chosen_gains

RECORDED = Path(__file__).resolve().parents[2] / "comparison" / "results.json"
"""The recorded comparison the book shows (written only by ``python -m flatnr compare
--record``)."""

OUTPUT = Path("out") / "comparison" / "results.json"
"""Where ``python -m flatnr compare --output`` writes by default in examples (the ignored
out/ folder)."""

STORED_CONTROLLERS = ("mpc", "nmpc")
"""The controllers whose positions a recording stores (:func:`trajectories_path`): the
expensive ones, which the book does not run live."""

STORED_EVERY = 5
"""A recording stores every this many control instants' positions (every 0.1 s)."""


def document(rows):
    """The JSON document of a recording: ``machine`` (``flatnr.bench.machine``, with the
    date and the load average when written), the load averages at the start and end of the
    comparison (``load_average_start``, ``load_average_end``: the rows' own, None when
    ``rows`` does not carry them), the loop's settings, the default gains
    (:func:`flatnr.comparison.tuning.chosen_gains`) and the ``rows`` of
    :func:`flatnr.comparison.study.compare` (non-finite numbers as
    null)."""
    from ..paper.benchmark import machine

    return {"machine": machine(), "command": "python -m flatnr compare",
            "load_average_start": getattr(rows, "load_average_start", None),
            "load_average_end": getattr(rows, "load_average_end", None),
            "control_period": CONTROL_PERIOD, "fine_step": FINE_STEP,
            "gains": [{key: list(value) if isinstance(value, tuple) else value
                       for key, value in row.items()} for row in chosen_gains()],
            "rows": [{key: json_value(value) for key, value in row.items()} for row in rows]}


def trajectories_path(output):
    """The positions stored with the recording ``output``: ``<stem>-trajectories.npz``."""
    output = Path(output)
    return output.with_name(f"{output.stem}-trajectories.npz")


def trajectory_key(task, controller, limited):
    """The key of a run's positions in a :func:`trajectories_path` file."""
    return f"{task}__{controller}__{'limits' if limited else 'free'}"


def write(rows, runs, output):
    """Write a recording: :func:`document` of ``rows`` as JSON to ``output``, and the
    positions (p_x, p_y) [m] every ``STORED_EVERY`` control instants of ``runs``
    (key → :class:`flatnr.comparison.loop.Run`) as compressed arrays of shape (2, count) next to it
    (:func:`trajectories_path`), all or none (:func:`flatnr.output.write_files`); a
    warning when the load average at the comparison's start, at its end or now exceeds
    the number of cores.

    Returns
    -------
    pathlib.Path
        ``output``.
    """
    output = Path(output)
    loads = [load for load in (getattr(rows, "load_average_start", None),
                               getattr(rows, "load_average_end", None), os.getloadavg())
             if load is not None]
    cores = os.cpu_count() or 1
    if any(load[0] > cores for load in loads):
        warnings.warn(f"the load average reached {max(load[0] for load in loads):.1f} on "
                      f"{cores} cores while recording: the step times are not an idle "
                      f"machine's; record again when the machine is quiet", stacklevel=2)
    output.parent.mkdir(parents=True, exist_ok=True)
    arrays = {key: result.states[::STORED_EVERY, :2].T.copy() for key, result in runs.items()}
    write_files({
        trajectories_path(output): lambda stream: np.savez_compressed(stream, **arrays),
        output: lambda stream: stream.write((json.dumps(document(rows), indent=1,
                                                        allow_nan=False, ensure_ascii=False)
                                             + "\n").encode())})
    return output


def recorded(path=RECORDED):
    """The recorded comparison (:func:`write`'s JSON document) at ``path``.

    Raises
    ------
    ParameterError
        When there is no recording at ``path`` (run ``python -m flatnr compare --record``).
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError("path", f"no recording at {path}; run python -m flatnr compare "
                                     f"--record (or --output {path})")
    return json.loads(path.read_text())


def recorded_positions(task, controller, limited, path=RECORDED):
    """The stored positions of one recorded run: times [s], shape (count,), and (p_x, p_y)
    [m], shape (2, count).

    Raises
    ------
    ParameterError
        When the recording has no positions of that run.
    """
    with np.load(trajectories_path(path)) as stored:
        key = trajectory_key(task, controller, limited)
        if key not in stored:
            raise ParameterError("controller", f"the recording stores the positions of "
                                               f"{', '.join(STORED_CONTROLLERS)} only, not "
                                               f"{key}")
        positions = stored[key]
    return np.arange(positions.shape[1]) * STORED_EVERY * CONTROL_PERIOD, positions
