"""The command line grown to the API: real conditions as options (limits, windup, noise and
its seed, delay, disc and half-plane barriers, CommonRoad's plant), units from the model's
declaration, the figure for any flat output with the error over time, the plan and the ETA
of ``compare`` and its ``--quick``, the short repr of a Simulation.

Every run here is checked against flatnr.simulate called with the keywords the options
stand for (the API as the oracle); every bad value gives one line naming its option, status
2, and writes nothing.
"""

import json
import math
import sys
from pathlib import Path

import matplotlib.figure
import matplotlib.patches
import numpy as np
import pytest
import sympy as sp
from test_cli import assert_one_line_error, run

import flatnr
from flatnr import commonroad, plants, progress
from flatnr.cli import compare as compare_command
from flatnr.cli import plots
from flatnr.comparison import study

TINY = "0.05"
"""The horizon of the runs whose numbers hardly matter (s)."""
ROOT = Path(__file__).resolve().parents[1]
LINE = '''import sympy as sp
import flatnr
from flatnr.symbols import flat_output_derivatives
q, w, u_q = sp.symbols("q w u_q", real=True)
((y_1,), (dy_1,), (ddy_1,)) = flat_output_derivatives(1, 2)
common = dict(states=(q, w), inputs=(u_q,), dynamics=(w, u_q), flat_output=(q,),
              parametrisation={q: y_1, w: dy_1, u_q: ddy_1})
model = flatnr.FlatModel("line", **common)
pendulum = flatnr.FlatModel("pendulum angle", output_units=("rad",), **common)
'''
"""A double integrator on a line: no units declared (``model``), and an angle in rad."""
SPACE = '''import sympy as sp
import flatnr
from flatnr.symbols import flat_output_derivatives
p = sp.symbols("p_1:4", real=True)
v = sp.symbols("v_1:4", real=True)
a = sp.symbols("a_1:4", real=True)
y, dy, ddy = flat_output_derivatives(3, 2)
model = flatnr.FlatModel("space mass", states=(*p, *v), inputs=a, dynamics=(*v, *a),
                         flat_output=p, output_units=("m", "m", "m"),
                         parametrisation={**dict(zip(p, y)), **dict(zip(v, dy)),
                                          **dict(zip(a, ddy))})
'''
"""A point mass in space: a flat output of three components, in metres."""


def bicycle(**options):
    return flatnr.simulate("bicycle", "sine", 30.0, 0.8, t_final=float(TINY), **options)


@pytest.fixture
def model_files(tmp_path):
    (tmp_path / "line.py").write_text(LINE)
    (tmp_path / "space.py").write_text(SPACE)
    return tmp_path


@pytest.mark.parametrize("argv, keywords", [
    (["--limit", "a=-1:1", "--limit", "omega_delta=-0.1:0.1", "--windup", "clamp"],
     {"limits": {"a": (-1.0, 1.0), "omega_delta": (-0.1, 0.1)}, "windup": "clamp"}),
    (["--limit", "v=:1.2", "--limit", "delta=-0.01:"],
     {"limits": {"v": (None, 1.2), "delta": (-0.01, None)}}),
    (["--limit", "p_x=-100:100", "--noise", "p_y=0.02", "--seed", "2"],
     {"limits": {"p_x": (-100.0, 100.0)}, "noise": {"p_y": 0.02}, "seed": 2}),
    (["--noise", "px=0.01", "--noise", "theta=1e-3", "--seed", "7"],
     {"noise": {"px": 0.01, "theta": 1e-3}, "seed": 7}),
    (["--delay", "0.01"], {"delay": 0.01}),
    (["--disc", "30,30,1", "--half-plane", "0,1,10"],
     {"barriers": [flatnr.barriers.Disc((30, 30), 1), flatnr.barriers.HalfPlane((0, 1), 10)]}),
])
def test_condition_options_are_simulates_keywords(capsys, argv, keywords):
    """Each option reaches flatnr.simulate as its keyword: the same run, bit for bit, and
    the time at each limit and the noise's seed in the summary."""
    status, out, err = run(capsys, "simulate", "bicycle", "sine", "--t-final", TINY, *argv,
                           "--json")
    assert (status, err) == (0, "")
    document = json.loads(out)
    expected = bicycle(**keywords)
    assert document["final_error"] == expected.error[-1]
    assert document.get("saturated_s", {}) == {name: float(seconds) for name, seconds
                                               in expected.saturated.items()}
    if "seed" in keywords:
        assert document["noise_seed"] == keywords["seed"] == expected.seed
    if "omega_delta" in keywords.get("limits", {}):
        assert document["saturated_s"]["omega_delta"] > 0


def test_noise_without_a_seed_prints_the_one_drawn(capsys):
    status, out, _ = run(capsys, "simulate", "bicycle", "sine", "--t-final", TINY, "--noise",
                         "px=0.01", "--json")
    seed = json.loads(out)["noise_seed"]
    assert status == 0 and json.loads(out)["final_error"] == \
        bicycle(noise={"px": 0.01}, seed=seed).error[-1]


def test_the_commonroad_plant(capsys):
    """--plant commonroad: CommonRoad's ST (BMW 320i) started at the bicycle's start,
    measured and actuated by flatnr.commonroad's maps, as the API runs it."""
    status, out, err = run(capsys, "simulate", "bicycle", "sine", "--t-final", TINY,
                           "--plant", "commonroad", "--limit", "omega_delta=-0.4:0.4",
                           "--json")
    assert (status, err) == (0, "")
    plant = plants.Plant(commonroad.dynamics,
                         commonroad.initial_state(12.0, -4.0, math.pi / 2, 1.0, 0.0),
                         measure=commonroad.measure, actuate=commonroad.actuate)
    expected = bicycle(plant=plant, limits={"omega_delta": (-0.4, 0.4)})
    assert json.loads(out)["final_error"] == expected.error[-1]


@pytest.mark.parametrize("argv, names", [
    (["--limit", "a"], ["argument --limit", "NAME=LOW:HIGH"]),
    (["--limit", "a=1"], ["argument --limit", "NAME=LOW:HIGH"]),
    (["--limit", "=1:2"], ["argument --limit"]),
    (["--limit", "a=x:1"], ["argument --limit", "'x'"]),
    (["--limit", "a=nan:1"], ["argument --limit", "nan"]),
    (["--limit", "a=1:1"], ["argument --limit", "low < high"]),
    (["--limit", "a=2:-1"], ["argument --limit", "low < high"]),
    (["--limit", "a=1e400:"], ["argument --limit"]),
    (["--limit", "nope=0:1"], ["argument --limit", "'nope'", "omega_delta"]),
    (["--limit", "omegadelta=-1:1", "--limit", "omega_delta=-2:2"],
     ["argument --limit", "limited twice"]),
    (["--limit", "a=-1:1", "--limit", "a=-2:2"], ["argument --limit", "'a'", "twice"]),
    (["--limit", "v=2:5"], ["argument --v0", "starts at 1", "[2, 5]"]),
    (["--limit", "p_x=-1:1", "--px0", "3"], ["argument --px0", "starts at 3"]),
    (["--windup", "clamp"], ["argument --windup", "only with --limit"]),
    (["--windup", "clip"], ["argument --windup", "'reinit'"]),
    (["--noise", "px"], ["argument --noise", "NAME=SIGMA"]),
    (["--noise", "px=-1"], ["argument --noise", ">= 0"]),
    (["--noise", "px=inf"], ["argument --noise", "finite"]),
    (["--noise", "nope=0.1"], ["argument --noise", "'nope'"]),
    (["--noise", "omega_delta=0.1"], ["argument --noise", "not a measured state"]),
    (["--noise", "px=0.1", "--noise", "px=0.2"], ["argument --noise", "twice"]),
    (["--seed", "3"], ["argument --seed", "only with --noise"]),
    (["--noise", "px=0.1", "--seed", "-1"], ["argument --seed", "[0, 2**32)"]),
    (["--noise", "px=0.1", "--seed", str(2**32)], ["argument --seed", "[0, 2**32)"]),
    (["--noise", "px=0.1", "--seed", "1.5"], ["argument --seed", "'1.5'"]),
    (["--delay", "-1"], ["argument --delay", ">= 0"]),
    (["--delay", "nan"], ["argument --delay"]),
    (["--delay", "inf"], ["argument --delay"]),
    (["--delay", "1e-5"], ["argument --delay", "half an Euler step"]),
    (["--delay", "1e308"], ["argument --delay", "not shorter than the run"]),
    (["--delay", "1", "--dt", "1e-320", "--t-final", "2"], ["argument --delay", "too many"]),
    (["--disc", "1"], ["argument --disc", "2 or more"]),
    (["--disc", "1,2,0"], ["argument --disc", "radius"]),
    (["--disc", "1,2,-1"], ["argument --disc", "radius"]),
    (["--disc", "x,2,1"], ["argument --disc", "'x'"]),
    (["--disc", "1,2,inf"], ["argument --disc", "finite"]),
    (["--disc", "1e200,0,1"], ["argument --disc", "overflows"]),
    (["--disc", "12,-4,1"], ["argument --disc", "violates"]),
    (["--half-plane", "0,0,1"], ["argument --half-plane", "zero"]),
    (["--half-plane", "0,1,-100"], ["argument --half-plane", "violates"]),
    (["--plant", "carla"], ["argument --plant", "'commonroad'"]),
    (["--plant", "commonroad", "--method", "accurate"], ["argument --method", "Euler"]),
    (["--plant", "commonroad", "--limit", "v=0:50"], ["argument --limit", "own state"]),
    (["--limit", "a=-1:1", "--method", "accurate"], ["argument --method", "Euler"]),
])
def test_bad_condition_values_are_one_line(capsys, tmp_path, argv, names):
    """A bad value of a real-condition option: one line naming that option, status 2,
    and no file (the CSV asked for is not written)."""
    status, out, err = run(capsys, "simulate", "bicycle", "sine", "--t-final", TINY, *argv,
                           "--csv", str(tmp_path / "run.csv"))
    assert_one_line_error(status, out, err, *names)
    assert list(tmp_path.iterdir()) == []


def test_the_commonroad_plant_needs_the_bicycle(capsys, tmp_path):
    status, out, err = run(capsys, "simulate", "unicycle", "sine", "--plant", "commonroad")
    assert_one_line_error(status, out, err, "argument --plant", "use the bicycle")


@pytest.mark.parametrize("model, unit", [("line.py:model", None), ("line.py:pendulum", "rad")])
def test_units_come_from_the_declaration(capsys, model_files, model, unit):
    """A model without units prints its error without any; an angle prints rad; the paper's
    vehicles print m (the summary's error_unit, the text's numbers)."""
    options = ["--alpha", "10", "--T", "0.5", "--initial", "q0=1", "--initial", "w0=0",
               "--t-final", TINY]
    status, out, err = run(capsys, "simulate", str(model_files / model), "sin(t)", *options)
    assert (status, err) == (0, "")
    line = next(text for text in out.splitlines() if text.startswith("final error"))
    number = line.split()[2].rstrip(",")
    float(number)
    assert line.startswith(f"final error {number}{' ' + unit if unit else ''}, max error")
    assert " m," not in line and not line.endswith(" m")
    status, out, _ = run(capsys, "simulate", str(model_files / model), "sin(t)", *options,
                         "--json")
    assert json.loads(out)["error_unit"] == unit
    status, out, _ = run(capsys, "simulate", "unicycle", "sine", "--t-final", TINY)
    assert " m, max error after 20 s" in out


def test_output_units_are_checked_and_kept():
    q, w, u = sp.symbols("q w u", real=True)
    y, dy, ddy = (flatnr.symbols.flat_output_derivative(1, j) for j in range(3))
    common = dict(states=(q, w), inputs=(u,), dynamics=(w, u), flat_output=(q,),
                  parametrisation={q: y, w: dy, u: ddy})
    for units, words in ((("m", "m"), "give 1 units"), ("m", "one unit text"),
                         ((1,), "one unit text")):
        with pytest.raises(flatnr.ParameterError, match=words) as caught:
            flatnr.FlatModel("line", output_units=units, **common)
        assert caught.value.parameter == "output_units"
    assert flatnr.FlatModel("line", **common).error_unit is None
    assert flatnr.bicycle.model.output_units == ("m", "m")
    assert flatnr.bicycle.model.with_parameters(l=3.0).output_units == ("m", "m")
    mixed = flatnr.FlatModel("mixed", output_units=("m",), **common)
    assert mixed.with_controller("mine", sp.Matrix([0])).error_unit == "m"


@pytest.fixture
def drawn_figures(monkeypatch):
    """The figures plot_run saves, with the data of their lines."""
    saved = []
    real = matplotlib.figure.Figure.savefig

    def savefig(figure, *args, **kwargs):
        saved.append([[(line.get_xdata(), line.get_ydata()) for line in ax.get_lines()]
                      for ax in figure.axes])
        return real(figure, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)
    return saved


def test_plot_of_a_one_component_output(capsys, model_files, drawn_figures):
    """A one-component flat output: y(t) against r(t) = sin t on the left, the tracking
    error over time on the right (the drawn samples of flatnr.simulate's run)."""
    png = model_files / "line.png"
    options = ["--alpha", "10", "--T", "0.5", "--initial", "q0=1", "--initial", "w0=0",
               "--t-final", "3"]
    status, out, err = run(capsys, "simulate", str(model_files / "line.py:model"), "sin(t)",
                           *options, "--plot", str(png))
    assert (status, err) == (0, "")
    assert png.read_bytes().startswith(b"\x89PNG") and png.stat().st_size > 1000
    (left, right), = drawn_figures
    (t, q), (t_r, r) = left
    np.testing.assert_array_equal(t, t_r)
    np.testing.assert_allclose(r, np.sin(t), atol=1e-15)
    assert q[0] == 1.0 and len(t) <= 3001 and t[0] == 0 and t[-1] == 3.0
    (t_e, error), = right
    np.testing.assert_array_equal(t_e, t)
    np.testing.assert_allclose(error, np.abs(np.sin(t) - q), rtol=1e-12, atol=1e-15)


def test_plot_of_a_three_component_output(capsys, model_files, drawn_figures):
    """Three components: each against its reference over time, and the error beside."""
    path = model_files / "space.svg"
    status, out, err = run(capsys, "simulate", str(model_files / "space.py:model"),
                           "cos(t), sin(t), t/10", "--alpha", "10", "--T", "0.5", "--t-final",
                           "1", *(f"--initial={key}0=0" for key in
                                  ("p1", "p2", "p3", "v1", "v2", "v3")), "--plot", str(path))
    assert (status, err) == (0, "")
    assert path.read_text().startswith("<?xml")
    (left, right), = drawn_figures
    assert len(left) == 6 and len(right) == 1
    np.testing.assert_allclose(left[1][1], np.cos(left[1][0]), atol=1e-15)
    np.testing.assert_allclose(left[5][1], left[5][0] / 10, atol=1e-15)


def test_plot_of_a_vehicle_has_the_error_panel(capsys, tmp_path, drawn_figures):
    status, _, err = run(capsys, "simulate", "bicycle", "sine", "--t-final", "2", "--plot",
                         str(tmp_path / "r.png"))
    assert (status, err) == (0, "")
    (left, right), = drawn_figures
    expected = flatnr.simulate("bicycle", "sine", 30.0, 0.8, t_final=2.0)
    index = plots.drawn_samples(expected)
    (t, error), = right
    np.testing.assert_array_equal(t, expected.t[index])
    np.testing.assert_allclose(error, expected.error[index], rtol=1e-12)


def test_plot_draws_the_barriers(capsys, tmp_path, monkeypatch):
    """--disc and --half-plane: the figure draws the disc's circle and the half-plane's
    boundary line n·y + offset = 0 (two points on it)."""
    drawn = []
    real = matplotlib.figure.Figure.savefig

    def savefig(figure, *args, **kwargs):
        drawn.append(figure.axes[0])
        return real(figure, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)
    status, _, err = run(capsys, "simulate", "bicycle", "sine", "--t-final", TINY, "--disc",
                         "30,30,1.5", "--half-plane", "1,1,20", "--plot", str(tmp_path / "r.png"))
    assert (status, err) == (0, "")
    (ax,) = drawn
    (circle,) = [patch for patch in ax.patches if isinstance(patch, matplotlib.patches.Circle)]
    assert tuple(circle.center) == (30.0, 30.0) and circle.radius == 1.5
    (line,) = [line for line in ax.lines if type(line).__name__ == "AxLine"]
    points = np.array([line.get_xy1(), line.get_xy2()])
    assert np.hypot(*np.diff(points, axis=0)[0]) > 0
    np.testing.assert_allclose(points[:, 0] + points[:, 1] + 20, 0.0, atol=1e-12)


def test_simulation_repr_is_short():
    """One line with the model, controller, α, T, dt, horizon, samples and the final and
    maximum error (in m for a vehicle), not the arrays."""
    result = bicycle()
    text = repr(result)
    assert "\n" not in text and len(text) < 250 and "array" not in text
    for part in ("bicycle", "sine", "flat controller", "alpha=30", "T=0.8", "dt=0.001",
                 "t_final=0.05", "51 samples", f"final error {result.error[-1]:.3g} m",
                 f"max error {result.error.max():.3g} m"):
        assert part in text, (part, text)


def test_compare_says_how_many_runs_and_how_long(capsys, monkeypatch):
    """compare on a terminal: the count of runs and their expected time first, then the
    runs (here a stub that records what it was asked)."""
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)   # the plan is for a terminal
    asked = []

    def compare(tasks, controllers, progress, keep):
        asked.append((tasks, controllers))
        progress(1, 2, "first")
        progress(2, 2, "second")
        return []

    monkeypatch.setattr(study, "compare", compare)
    status, out, err = run(capsys, "compare", "--quick")
    assert status == 0 and asked == [(["lane-change"], list(compare_command.QUICK_CONTROLLERS))]
    plan = err.splitlines()[0]
    seconds = sum(compare_command.expected_seconds(["lane-change"],
                                                   list(compare_command.QUICK_CONTROLLERS)))
    assert plan.startswith("compare: 10 runs (1 task × 5 controllers × without and with "
                           "limits), expected about ") and progress.duration(seconds) in plan
    assert "2/2 second" in err
    status, out, err = run(capsys, "compare")
    assert err.splitlines()[0].startswith("compare: 72 runs (6 tasks × 6 controllers")
    assert "--quick takes about" in err.splitlines()[0]


def test_the_expected_times_follow_the_recorded_comparison():
    """STEP_US is the recorded mean step time per controller (within 10 %), and the
    expected time of a run is its control steps times the step and loop time."""
    rows = json.loads((ROOT / "comparison" / "results.json").read_text())["rows"]
    for name, step in compare_command.STEP_US.items():
        recorded = [row["step_us_mean"] for row in rows if row["controller"] == name]
        assert step == pytest.approx(np.mean(recorded), rel=0.1), name
    (first, limited), = [compare_command.expected_seconds(["lane-change"], ["nr"])]
    assert first == limited == pytest.approx(10.0 / 0.02 * (10.0 + 100.0) * 1e-6)


@pytest.mark.parametrize("argv", [["--quick", "--tasks", "sine"], ["--quick", "--record"],
                                  ["--quick", "--controllers", "nr"]])
def test_quick_is_its_own_choice(capsys, monkeypatch, argv):
    monkeypatch.setattr(study, "compare", lambda *a, **k: pytest.fail("compared"))
    assert_one_line_error(*run(capsys, "compare", *argv), "argument --quick")


def test_progress_bar_estimates_the_time_left(capsys, monkeypatch):
    """The bar's estimate: the time so far scaled by the expected work left over the work
    done (uniform without expectations); the clock is a stub."""
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)   # the bar is for a terminal
    clock = iter([100.0, 130.0, 190.0, 200.0])
    monkeypatch.setattr(progress.time, "monotonic", lambda: next(clock))
    bar = progress.ProgressBar(expected=[1.0, 3.0, 6.0])
    bar(1, 3, "one")
    assert "1/3 one, 30 s, ~4 min 30 s left" in capsys.readouterr().err
    bar(2, 3, "two")
    assert capsys.readouterr().err.endswith("2/3 two, 1 min 30 s, ~2 min 15 s left")
    bar(3, 3, "three")
    last = capsys.readouterr().err
    assert last.endswith("\n") and last.rstrip().endswith("3/3 three, 1 min 40 s")
    monkeypatch.setattr(progress.time, "monotonic", iter([0.0, 10.0]).__next__)
    uniform = progress.ProgressBar()
    uniform(1, 5, "a")
    assert "~40 s left" in capsys.readouterr().err


def test_run_text_of_a_failed_run_names_the_conditions(capsys):
    """A run that fails (here: diverges) names its options, the conditions included."""
    status, out, err = run(capsys, "simulate", "unicycle", "sine", "--alpha", "1e6",
                           "--t-final", "2", "--limit", "v=-100:100", "--delay", "0.002")
    assert_one_line_error(status, out, err, "--limit v=-100.0:100.0", "--delay 0.002")


def test_readme_lists_the_new_options():
    text = (ROOT / "README.md").read_text()
    for option in ("--limit", "--windup", "--noise", "--seed", "--delay", "--disc",
                   "--half-plane", "--plant commonroad", "--quick"):
        assert option in text, option

