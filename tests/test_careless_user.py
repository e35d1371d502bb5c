"""A careless new user tries the new features: every bad input found so far gets one
ParameterError naming its parameter (one line ``flatnr: error: argument X: ...`` and
status 2 on the command line), leaves no file behind and reports no NaN or inf."""

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import flatnr
from flatnr import barriers, baselines, cli, commonroad, comparison, delay, plants
from flatnr.comparison import recording
from flatnr.comparison import study as comparison_study

TINY = 0.05
"""The horizon [s] of runs whose numbers do not matter."""


def bicycle(**options):
    return flatnr.simulate("bicycle", "sine", 30.0, 0.8, t_final=TINY, **options)


def batch(**options):
    return flatnr.simulate_batch("bicycle", "sine", alpha=[30.0, 31.0], T=0.8, t_final=TINY,
                                 **options)


def study(**options):
    return flatnr.monte_carlo("bicycle", "sine", alpha=30.0, T=0.8, t_final=TINY,
                              **({"runs": 2, "seed": 1} | options))


def moving(t, x, u):
    """The dynamic bicycle's field (l = 2.5 m), as a user's Plant would give it."""
    return np.array([x[3] * math.cos(x[2]), x[3] * math.sin(x[2]),
                     x[3] * math.tan(x[4]) / 2.5, u[0], u[1]])


SINE_START = (12.0, -4.0)
"""The paper's start of the sine reference (the flat output y(0) of ``bicycle()``)."""
TASK = flatnr.tracking_tasks.get_task("sine")

REFUSED = {
    "limits beyond the float range": (lambda: bicycle(limits={"a": (-10**400, 1.0)}),
                                      "limits"),
    "a delay longer than the run": (lambda: bicycle(delay=10.0), "delay"),
    "a delay beyond any int": (lambda: bicycle(delay=1e300), "delay"),
    "a delay that rounds to no step": (lambda: bicycle(delay=4e-4), "delay"),
    "a Plant x0 of text": (lambda: plants.Plant(moving, ["a"] * 5), "x0"),
    "a Plant whose f returns the wrong shape": (
        lambda: bicycle(plant=plants.Plant(lambda t, x, u: [0.0], [12, -4, 1.57, 1, 0])),
        "dynamics"),
    "a Plant whose f returns None": (
        lambda: bicycle(plant=plants.Plant(lambda t, x, u: None, [12, -4, 1.57, 1, 0])),
        "dynamics"),
    "an empty list of barriers": (lambda: bicycle(barriers=[]), "barriers"),
    "barriers = 0": (lambda: bicycle(barriers=0), "barriers"),
    "barriers as text": (lambda: bicycle(barriers="disc"), "barriers"),
    "a start at the centre of the disc": (
        lambda: bicycle(barriers=barriers.Disc(SINE_START, 1.0)), "barriers"),
    "a start inside the disc": (
        lambda: bicycle(barriers=barriers.Disc((0, 0), 1.0), px0=0.5, py0=0.0), "barriers"),
    "a start on the unsafe side of a half-plane": (
        lambda: bicycle(barriers=barriers.HalfPlane((1, 0), -20.0)), "barriers"),
    "a disc whose radius squared overflows": (lambda: barriers.Disc((0, 0), 1e200), "radius"),
    "a normal given as a set": (lambda: barriers.HalfPlane({1, 0}, 1.0), "normal"),
    "a Monte-Carlo range beyond the float range": (
        lambda: study(initial={"px0": (-1e308, 1e308)}), "px0"),
    "a Monte-Carlo spread beyond the float range": (
        lambda: study(initial={"px0": 1e308}), "px0"),
    "an Executor class, not an executor": (
        lambda: study(executor=ThreadPoolExecutor), "executor"),
    "an unknown keyword of monte_carlo": (lambda: study(colour="red"), "colour"),
    "chunk = 0 without an executor": (lambda: batch(chunk=0), "chunk"),
    "a seed per run of the wrong length": (
        lambda: batch(noise={"px": 0.1}, seed=[1, 2, 3]), "seed"),
    "seeds of two dimensions": (lambda: batch(noise={"px": 0.1}, seed=[[1, 2]]), "seed"),
    "barriers in simulate_batch": (
        lambda: batch(barriers=barriers.Disc((50, 50), 1.0)), "barriers"),
    "a delay longer than the batch's runs": (lambda: batch(delay=5.0), "delay"),
    "a reference name for pure pursuit": (
        lambda: baselines.get("pure-pursuit")(TASK.model, "sine"), "reference"),
    "a reference name for NR": (lambda: baselines.get("nr")(TASK.model, "sine"), "reference"),
    "a reference of one component for NR": (
        lambda: baselines.get("nr")(TASK.model, flatnr.Reference.from_expressions(
            [flatnr.t])), "reference"),
    "an NR control period longer than T": (
        lambda: baselines.get("nr")(TASK.model, TASK.reference, dt=0.02, T=0.01), "dt"),
    "an unknown gain": (lambda: comparison.run("nr", "sine", gains={"alfa": 1.0},
                                               duration=0.1), "gains"),
    "gains as a list": (lambda: comparison.run("nr", "sine", gains=[1.0], duration=0.1),
                        "gains"),
    "a run shorter than a control period": (
        lambda: comparison.run("nr", "sine", duration=1e-3), "duration"),
    "a controller without step and reset": (
        lambda: comparison.run(object(), "sine", duration=0.1), "controller"),
    "a delay margin of a chain that is never stable": (
        lambda: delay.delay_margin(5, 30.0, 0.8), "k"),
    "a delay margin whose polynomial overflows": (
        lambda: delay.delay_margin(1, 1e300, 1.0), "alpha"),
    "a normalised delay margin whose polynomial overflows": (
        lambda: delay.normalised_delay_margin(0, 1e300), "alpha"),
    "an ST state of text": (lambda: commonroad.dynamics(0.0, "abcdefg", [0, 0]), "x"),
    "an ST state of many columns": (lambda: commonroad.dynamics(0.0, np.zeros((7, 3)), [0, 0]),
                                    "x"),
    "an input as a dict": (lambda: commonroad.actuate({"a": 1, "omega_delta": 2}), "u"),
    "a steering angle outside the BMW's range": (
        lambda: commonroad.initial_state(0, 0, 0, 1, math.pi / 2), "delta"),
    "a NaN speed": (lambda: commonroad.initial_state(0, 0, 0, math.nan, 0), "v"),
    "a position as text": (lambda: commonroad.initial_state("0", 0, 0, 1, 0), "p_x"),
}


@pytest.mark.parametrize("case", REFUSED)
def test_refused_with_one_named_parameter_error(case):
    call, parameter = REFUSED[case]
    with pytest.raises(flatnr.ParameterError) as caught:
        call()
    assert caught.value.parameter == parameter
    assert str(caught.value).startswith(f"{parameter}: ") and "\n" not in str(caught.value)


def test_monte_carlo_message_names_no_empty_draw():
    with pytest.raises(flatnr.ParameterError, match=r"^delay: run 0: delay = 10 s"):
        study(delay=10.0)


def test_delays_that_round_to_whole_steps_still_run():
    """A delay that is not a multiple of dt is rounded (the chapter's factor · τ), and one of
    1.5 steps acts: the plant's first inputs are u_0 for round(1.5) = 2 steps."""
    run = bicycle(delay=1.5e-3)
    inputs = run.applied
    assert np.array_equal(inputs[1], inputs[0]) and np.array_equal(inputs[2], inputs[0])
    assert not np.array_equal(inputs[3], inputs[0])
    assert np.array_equal(run.z, bicycle(delay=2e-3).z)


def test_huge_half_plane_normal_compiles_and_stays_safe():
    """A normal of 1e200 makes integer constants numba cannot type; the law's constants are
    floats then, and the filter gives the same h up to the scale as a unit normal."""
    huge = bicycle(barriers=barriers.HalfPlane((1e200, 0.0), 0.0))
    unit = bicycle(barriers=barriers.HalfPlane((1.0, 0.0), 0.0))
    assert np.allclose(huge.barrier[:, 0] / 1e200, unit.barrier[:, 0], rtol=1e-9)
    assert np.all(huge.barrier >= 0)


def test_a_generator_of_barriers_is_every_barrier():
    run = bicycle(barriers=(b for b in [barriers.Disc((30, 30), 1.0),
                                        barriers.HalfPlane((1, 0), 0.0)]))
    assert len(run.barriers) == 2 and run.barrier.shape == (len(run.t), 2)
    expected = np.hypot(run.w[:, 0] - 30, run.w[:, 1] - 30) ** 2 - 1
    assert np.allclose(run.barrier[:, 0], expected)


def test_the_disc_boundary_is_an_allowed_start():
    """h(y(0)) = 0 is safe (the disc is open)."""
    run = bicycle(barriers=barriers.Disc((SINE_START[0] - 2.0, SINE_START[1]), 2.0))
    assert run.barrier[0, 0] == pytest.approx(0.0, abs=1e-12)


def cli_run(capsys, *argv):
    status = cli.main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def assert_one_line(status, out, err, argument):
    assert (status, out) == (2, ""), err
    assert err.startswith(f"flatnr: error: argument {argument}: ") and err.count("\n") == 1, err


@pytest.mark.parametrize("argv", [["--record", "--tasks", "sine"],
                                  ["--record", "--controllers", "nr"]])
def test_compare_record_refuses_a_partial_comparison(capsys, argv):
    before = comparison.RECORDED.read_bytes() if comparison.RECORDED.exists() else None
    assert_one_line(*cli_run(capsys, "compare", *argv), "--record")
    after = comparison.RECORDED.read_bytes() if comparison.RECORDED.exists() else None
    assert after == before


def test_compare_output_under_a_file_is_refused_before_the_runs(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert_one_line(*cli_run(capsys, "compare", "--tasks", "sine", "--controllers", "nr",
                             "--output", str(blocker / "x.json")), "--output")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_compare_write_failure_leaves_nothing(monkeypatch, tmp_path):
    """A write that fails half-way removes its temporary files (no partial recording)."""
    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(recording, "document", fail)
    result = comparison.run("nr", "sine", duration=0.1)
    with pytest.raises(OSError):
        comparison.write([], {"sine__nr__free": result}, tmp_path / "x.json")
    assert list(tmp_path.iterdir()) == []


def test_compare_write_error_is_one_line_and_no_table(capsys, monkeypatch, tmp_path):
    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(comparison_study, "write", fail)
    monkeypatch.setattr(comparison_study, "compare", lambda *args, **kwargs: [])
    assert_one_line(*cli_run(capsys, "compare", "--output", str(tmp_path / "x.json")),
                    "--output")
