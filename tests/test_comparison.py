"""The comparison: the common plant loop against an independent integrator, the metrics against
hand computations on a hand-made run, the tuning sweep against the stored gains, the CLI rows."""

import io
import json
import math
from contextlib import redirect_stdout

import numpy as np
import pytest
import sympy as sp
from flatnr.tracking_tasks import Task
from scipy.integrate import solve_ivp

import flatnr
from flatnr import baselines, cli, comparison, tracking_tasks
from flatnr.cli import compare as cli_compare


class Constant:
    """A controller that always asks for the same (a, ω_δ)."""

    name = "constant"

    def __init__(self, command):
        self.command = np.array(command, dtype=float)

    def reset(self, state, t=0.0):
        pass

    def step(self, state, t):
        return self.command


def line_task(duration=2.0, transient=0.0, limits=None):
    reference = flatnr.Reference.from_expressions([flatnr.t, sp.Integer(0)], name="line")
    return Task("line", flatnr.bicycle.model, reference, duration, (0.0, 0.0, 0.0, 1.0, 0.0),
                transient, limits or tracking_tasks.LIMITS)


def test_plant_field_is_the_numeric_field():
    model = flatnr.bicycle.model.with_parameters(l=2.9)
    field = comparison.plant_field(model)
    rng = np.random.default_rng(1)
    for z in rng.uniform(-1, 1, size=(5, 8)) + np.array([0, 0, 0, 3, 0, 0, 0, 0]):
        np.testing.assert_allclose(field(*z), model.numeric.field()(*z), rtol=1e-13)


def test_plant_loop_against_an_ode_solver():
    task = line_task(duration=3.0)
    result = comparison.run(Constant([0.4, 0.1]), task, fine_step=1e-4)
    l = 2.0  # noqa: E741 (the wheelbase of flatnr.bicycle.model)

    def bicycle(t, x):
        return [x[3] * math.cos(x[2]), x[3] * math.sin(x[2]), x[3] / l * math.tan(x[4]), 0.4,
                0.1]

    exact = solve_ivp(bicycle, (0.0, 3.0), task.initial, t_eval=result.t, rtol=1e-10,
                      atol=1e-12)
    np.testing.assert_allclose(result.states, exact.y.T, atol=2e-3)


def test_limits_clip_the_plant_inputs_and_delta():
    limits = {"a": (-1.0, 0.5), "omega_delta": (-0.2, 0.2), "delta": (-0.1, 0.1)}
    task = line_task(limits=limits)
    result = comparison.run(Constant([3.0, 1.0]), task, limits=True)
    np.testing.assert_array_equal(result.inputs, np.tile([0.5, 0.2], (len(result.t), 1)))
    assert result.states[:, 4].max() == pytest.approx(0.1, abs=1e-15)
    np.testing.assert_allclose(result.states[:, 3], 1.0 + 0.5 * result.t, rtol=1e-12)
    scores = comparison.metrics(result)
    assert scores["violations"] == 1.0
    assert scores["exceeded"] == 0
    assert scores["saturated"] == 1.0


def test_metrics_against_a_hand_made_run():
    """r(t) = (t, 0); the run is 2 m off before t = 1 s, then 0.3 m to the side with θ 0.1
    rad off (written as 2π + 0.1), a = 1 m/s² and ω_δ = -0.5 rad/s applied, and a command
    outside the limits in one period of every four."""
    task = line_task(duration=2.0, transient=1.0)
    t = np.arange(201) * 0.01
    states = np.column_stack([t, np.where(t < 1.0 - 1e-9, 2.0, 0.3), np.full_like(t, 2 * np.pi
                              + 0.1), np.ones_like(t), np.zeros_like(t)])
    inputs = np.tile([1.0, -0.5], (201, 1))
    commands = inputs.copy()
    commands[::4, 0] = 10.0
    result = comparison.Run(task, "hand", None, t, states, commands, inputs,
                            np.arange(200, dtype=np.int64) * 1000)
    scores = comparison.metrics(result)
    assert scores["rms_error"] == pytest.approx(0.3, rel=1e-12)
    assert scores["max_error"] == pytest.approx(0.3, rel=1e-12)
    assert scores["rms_heading_error"] == pytest.approx(0.1, rel=1e-9)
    assert scores["rms_acceleration"] == pytest.approx(1.0)
    assert scores["rms_steering_rate"] == pytest.approx(0.5)
    assert scores["violations"] == pytest.approx(50 / 200)
    assert scores["saturated"] == 0.0 and scores["completed"]
    mean, p99 = comparison.step_times(result)
    assert mean == pytest.approx(np.arange(200).mean())
    assert p99 == pytest.approx(197.01)


def test_solver_failures_are_counted_and_marked():
    """A run with 2 of 100 solves at the iteration limit and 1 inaccurate is marked (3 % >
    1 %) in its counts and in the table; one with a single failure in 200 is not."""
    result = comparison.run(Constant([0.0, 0.0]), line_task(duration=0.1))
    result.outcomes = {"solved": 97, "inaccurate": 1, "iteration_limit": 2, "infeasible": 0,
                       "failed": 0}
    counts = comparison.solver_counts(result)
    assert counts == {"solves": 100, "iteration_limit": 2, "inaccurate": 1, "infeasible": 0,
                      "solver_errors": 0, "failed_solves": 0.03, "solver_failed": True}
    row = {"task": "line", "controller": "constant", "limits": False,
           **comparison.metrics(result), "step_us_mean": 1.0, "step_us_p99": 1.0,
           "failure": None, **counts}
    assert "SOLVER FAILED in 3% of 100 solves (2 at the iteration limit, 1 inaccurate" in \
        comparison.table([row])
    result.outcomes = {"solved": 199, "inaccurate": 1}
    assert not comparison.solver_counts(result)["solver_failed"]


def test_a_diverging_run_scores_infinite_errors():
    result = comparison.run(Constant([1e9, 0.0]), line_task())
    assert result.failure is not None and "diverged" in result.failure
    assert comparison.metrics(result)["rms_error"] == math.inf


def defaults(name):
    """The default gains of controller ``name`` that its sweep covers, as JSON reads them."""
    grid = comparison.GRIDS[name]
    return json.loads(json.dumps({gain: baselines.get(name).DEFAULTS[gain] for gain in grid}))


def test_the_rule_takes_the_cheapest_within_the_tolerance():
    """A hand-made table: for the MPC the shortest horizon whose score is within a
    millimetre of the best, the lower score among equal horizons; for NR the lowest score."""
    table = [{"gains": {"N": 20, "Q": 1}, "score": 0.0035},
             {"gains": {"N": 40, "Q": 1}, "score": 0.0019},
             {"gains": {"N": 40, "Q": 2}, "score": 0.0012},
             {"gains": {"N": 60, "Q": 1}, "score": 0.0010}]
    assert comparison.tuning.choose("mpc", table) == {"N": 40, "Q": 2}
    assert comparison.tuning.choose("nr", table) == {"N": 60, "Q": 1}
    assert comparison.TOLERANCE == 1e-3


PENDING = {"mpc": "the rule picks N = 40, Q_p = 100, R = 0.1; the defaults (N = 60, "
                   "Q_p = 1000, R = 1) stay those of the recorded comparison until it is "
                   "recorded again on an idle machine",
           "nmpc": "the rule picks N = 40, Q_p = 10000; the defaults (the MPC's, N = 60, "
                   "Q_p = 1000) stay those of the recorded comparison until it is recorded "
                   "again on an idle machine"}
"""Controllers whose defaults await a new recording of the comparison."""


@pytest.mark.parametrize("name", [
    pytest.param(name, marks=pytest.mark.xfail(strict=True, reason=PENDING[name]))
    if name in PENDING else name for name in comparison.GRIDS])
def test_the_stored_gains_are_what_the_recorded_sweep_picks(name):
    """The recorded sweep (comparison/tuning.json) covers today's grid, and the rule picks
    today's defaults from it."""
    sweep = comparison.tuning.recorded_tuning()["sweeps"][name]
    assert sweep["grid"] == json.loads(json.dumps(comparison.GRIDS[name]))
    assert comparison.tuning.choose(name, sweep["table"]) == defaults(name)


SAMPLED = {"nr": None, "pure-pursuit": None, "stanley": None, "lqr": None,
           "mpc": ("tuning-lane-change", True), "nmpc": ("tuning-lane-change", False)}
"""Which runs of the chosen combination each sample reruns: all four (None), or one
(task, limited) of the costly controllers."""


@pytest.mark.parametrize("name", list(comparison.GRIDS))
def test_a_sample_of_the_recorded_sweep_is_reproduced(name):
    """Rerun the chosen combination of each sweep (the costly controllers on one run): its
    recorded scores come back exactly."""
    document = comparison.tuning.recorded_tuning()
    row = next(row for row in document["sweeps"][name]["table"]
               if row["gains"] == defaults(name))
    tasks = {task.name: task for task in tracking_tasks.tuning_tasks()}
    runs = [(task, limited) for task in document["tasks"] for limited in (False, True)]
    chosen = runs if SAMPLED[name] is None else [SAMPLED[name]]
    for task, limited in chosen:
        result = comparison.run(name, tasks[task], limits=limited)
        expected = row["runs"][runs.index((task, limited))]
        assert comparison.metrics(result)["rms_error"] == pytest.approx(expected, rel=1e-9)


def test_compare_json_rows_have_the_fields():
    parser = __import__("argparse").ArgumentParser()
    cli_compare.add_arguments(parser)
    arguments = parser.parse_args(["--tasks", "lane-change", "--controllers",
                                   "pure-pursuit,stanley", "--json"])
    output = io.StringIO()
    with redirect_stdout(output):
        assert cli_compare.main(arguments) == 0
    rows = json.loads(output.getvalue())
    assert [(row["controller"], row["limits"]) for row in rows] == [
        ("pure-pursuit", False), ("pure-pursuit", True), ("stanley", False), ("stanley", True)]
    for row in rows:
        assert {"task", "controller", "limits", "rms_error", "max_error", "step_us_mean",
                "step_us_p99", "solves", "iteration_limit", "inaccurate", "infeasible",
                "failed_solves", "solver_failed"} <= set(row)
        assert row["solves"] == 0 and row["failed_solves"] is None
        assert row["task"] == "lane-change"
        assert 0 <= row["rms_error"] <= row["max_error"] < 0.5
        assert row["step_us_mean"] > 0 and row["step_us_p99"] > 0


def test_compare_on_the_command_line_refuses_unknown_names(capsys):
    assert cli.main(["compare", "--controllers", "pid"]) == 2
    assert "--controllers" in capsys.readouterr().err


def test_core_step_time_of_nr():
    task = Task("short sine", flatnr.bicycle.model, flatnr.sine(), 0.5,
                (12.0, -4.0, math.pi / 2, 1.0, 0.0), 0.0, tracking_tasks.LIMITS)
    assert comparison.core_step_us(task, 30.0, 0.8) > 0


def test_lane_change_meets_the_plan_end_conditions():
    reference = tracking_tasks.lane_change()
    flag = reference.derivatives(np.array([0.0, 10.0]), 2)
    np.testing.assert_allclose(flag[0].T, [[0.0, -2.0], [100.0, 2.0]], atol=1e-8)
    np.testing.assert_allclose(flag[1].T, [[10.0, 0.0], [10.0, 0.0]], atol=1e-8)
    np.testing.assert_allclose(flag[2], 0.0, atol=1e-8)


def test_stanley_course_passes_the_way_points_at_30_km_per_hour():
    course = tracking_tasks.stanley_course()
    times = np.linspace(0.0, course.length / tracking_tasks.STANLEY_SPEED, 3001)
    positions = course(times)
    for point in tracking_tasks.COURSE_POINTS:
        assert np.min(np.hypot(*(positions - np.array(point)[:, None]))) < 0.05
    speed = np.hypot(*course.derivatives(times, 1)[1])
    np.testing.assert_allclose(speed, 30 / 3.6, rtol=1e-3)


def test_the_recording_is_complete_with_todays_predictive_gains():
    """The recording has a row for every task, controller and limit, and its rows of the
    controllers whose positions it stores were run with today's default gains (their
    values; which of them are tuned is today's page)."""
    document = comparison.recorded()

    def values(gains):
        return {(row["controller"], row["gain"]): row["value"] for row in gains
                if row["controller"] in comparison.STORED_CONTROLLERS}

    assert values(document["gains"]) == values(comparison.document([])["gains"])
    assert document["machine"]["date"] and document["machine"]["cpu"]
    rows = {(row["task"], row["controller"], row["limits"]) for row in document["rows"]}
    assert len(rows) == len(tracking_tasks.tasks()) * len(comparison.CONTROLLERS) * 2


@pytest.mark.parametrize("controller", comparison.STORED_CONTROLLERS)
def test_the_recorded_predictive_rows_are_reproduced(controller):
    """Rerun the mpc and nmpc rows of the recording on the lane change with limits: the
    accuracy and effort scores and the stored positions must be the recorded ones."""
    document = comparison.recorded()
    rows = {(row["task"], row["controller"], row["limits"]): row for row in document["rows"]}
    result = comparison.run(controller, "lane-change", limits=True)
    scores = comparison.metrics(result)
    row = rows["lane-change", controller, True]
    for key in comparison.METRICS:
        assert scores[key] == pytest.approx(row[key], rel=1e-9, abs=1e-15), key
    times, positions = comparison.recorded_positions("lane-change", controller, True)
    np.testing.assert_allclose(positions, result.states[::comparison.STORED_EVERY, :2].T,
                               rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(times, result.t[::comparison.STORED_EVERY], atol=1e-12)


def test_compare_writes_a_recording_with_output(tmp_path):
    output = tmp_path / "comparison" / "rows.json"
    parser = __import__("argparse").ArgumentParser()
    cli_compare.add_arguments(parser)
    arguments = parser.parse_args(["--tasks", "lane-change", "--controllers", "stanley,mpc",
                                   "--output", str(output)])
    with redirect_stdout(io.StringIO()):
        assert cli_compare.main(arguments) == 0
    document = comparison.recorded(output)
    assert [(row["controller"], row["limits"]) for row in document["rows"]] == [
        ("stanley", False), ("stanley", True), ("mpc", False), ("mpc", True)]
    assert {"cpu", "date"} <= set(document["machine"])
    assert document["control_period"] == comparison.CONTROL_PERIOD
    times, positions = comparison.recorded_positions("lane-change", "mpc", True, output)
    assert positions.shape == (2, len(times))
    reference = tracking_tasks.lane_change()(times)
    assert np.max(np.hypot(*(positions - reference))) < 0.05
    with pytest.raises(flatnr.ParameterError, match="stores the positions"):
        comparison.recorded_positions("lane-change", "stanley", True, output)


def test_record_and_output_together_are_refused(capsys):
    assert cli.main(["compare", "--record", "--output", "x.json"]) == 2
    assert "--record" in capsys.readouterr().err


def test_side_by_side_times_each_controller_in_turn():
    times = comparison.side_by_side("lane-change", ("nr", "stanley"), steps=20, repeats=2)
    assert set(times) == {"nr", "stanley"}
    for entry in times.values():
        assert entry["steps"] == 40
        assert 0 < entry["median_us"] <= entry["p99_us"]


def test_chosen_gains_are_the_constructors_defaults():
    import inspect

    classes = {name: baselines.get(name) for name in comparison.CONTROLLERS}
    for row in comparison.chosen_gains():
        parameters = inspect.signature(classes[row["controller"]]).parameters
        if row["gain"] in parameters and not isinstance(row["value"], str):
            assert parameters[row["gain"]].default == row["value"], row
        assert row["tuned"] == (row["gain"] in comparison.GRIDS.get(row["controller"], {}))


def test_a_recording_stores_the_load_and_warns_on_a_busy_machine(tmp_path, monkeypatch):
    """The comparison's rows carry the load averages at its start and end, the recording
    stores them, and writing warns when a load exceeds the cores."""
    rows = comparison.compare(["lane-change"], ["nr"], core=False)
    assert len(rows.load_average_start) == len(rows.load_average_end) == 3
    monkeypatch.setattr("os.cpu_count", lambda: 1)
    rows.load_average_start = [5.0, 5.0, 5.0]
    with pytest.warns(UserWarning, match="load average reached .* on 1 cores"):
        comparison.write(rows, {}, tmp_path / "x.json")
    document = comparison.recorded(tmp_path / "x.json")
    assert document["load_average_start"] == [5.0, 5.0, 5.0]
    assert len(document["load_average_end"]) == 3
