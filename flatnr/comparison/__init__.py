"""Against the usual trackers: flat NR beside pure pursuit, Stanley, LQR, MPC and NMPC.

:mod:`~flatnr.comparison.baselines` (the trackers, one class a module),
:mod:`~flatnr.comparison.tasks` (the tracking tasks and the tuning task) and
:mod:`~flatnr.comparison.study` (one plant loop for everyone, the metrics, the tuning and the
recording).
"""

from . import baselines, tasks
from .study import (
    CHEAPER,
    CONTROLLERS,
    GRIDS,
    METRICS,
    OUTPUT,
    RECORDED,
    TOLERANCE,
    Run,
    chosen_gains,
    compare,
    core_step_us,
    document,
    json_value,
    metrics,
    recorded,
    recorded_positions,
    run,
    side_by_side,
    step_times,
    table,
    trajectories_path,
    trajectory_key,
    tune,
    write,
)

__all__ = ["CHEAPER", "CONTROLLERS", "GRIDS", "METRICS", "OUTPUT", "RECORDED", "Run",
           "TOLERANCE", "baselines", "chosen_gains", "compare",
           "core_step_us", "document", "json_value", "metrics", "recorded", "recorded_positions",
           "run", "side_by_side", "step_times", "table", "tasks", "trajectories_path",
           "trajectory_key", "tune", "write"]
