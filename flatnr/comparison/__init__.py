"""Against the usual trackers: flat NR beside pure pursuit, Stanley, LQR, MPC and NMPC.

:mod:`~flatnr.comparison.baselines` (the trackers, one class a module),
:mod:`~flatnr.comparison.tasks` (the tracking tasks and the tuning task),
:mod:`~flatnr.comparison.loop` (one plant loop for everyone and the metrics),
:mod:`~flatnr.comparison.tuning` (the gains' sweep), :mod:`~flatnr.comparison.recording`
(the recording the book reads) and :mod:`~flatnr.comparison.study` (the comparison's table).
"""

from . import baselines, loop, recording, tasks, tuning
from .study import (
    CHEAPER,
    CONTROL_PERIOD,
    CONTROLLERS,
    GRIDS,
    METRICS,
    OUTPUT,
    RECORDED,
    STORED_CONTROLLERS,
    STORED_EVERY,
    TOLERANCE,
    Run,
    chosen_gains,
    compare,
    core_step_us,
    document,
    json_value,
    metrics,
    plant_field,
    recorded,
    recorded_positions,
    run,
    side_by_side,
    solver_counts,
    step_times,
    table,
    trajectories_path,
    trajectory_key,
    tune,
    write,
)

__all__ = ["CHEAPER", "CONTROLLERS", "CONTROL_PERIOD", "GRIDS", "METRICS", "OUTPUT", "RECORDED",
           "Run", "STORED_CONTROLLERS", "STORED_EVERY", "TOLERANCE", "baselines",
           "chosen_gains", "compare", "core_step_us", "document", "json_value", "loop",
           "metrics", "plant_field", "recorded", "recorded_positions", "recording", "run",
           "side_by_side", "solver_counts", "step_times", "table", "tasks", "trajectories_path",
           "trajectory_key", "tune", "tuning", "write"]
