"""The §V figures of flatnr.figures and the vehicle helpers of flatnr.plotting.

Fast mode: every run here is the paper's scenario cut short (t_final of a few
seconds instead of 100 s), so the test checks the figures' construction and data,
not the long-run behaviour (the notebooks 07 and 08 check that).
"""

import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.quiver import Quiver  # noqa: E402

from flatnr import ParameterError, figures, plotting  # noqa: E402

FAST = 3.0
"""The shortened horizon [s] of the fast mode (the paper's is 100 s)."""

PAPER_CAPTIONS = {
    "unicycle_trajectory":
        "Kinematic unicycle simulated to follow two reference trajectories (sine wave on the "
        "left and spiral on the right). The reference trajectories are plotted in red, while "
        "the unicycle trajectory is in blue (overlapping with red). Arrows show the heading "
        "of the unicycle at 1 second time intervals.",
    "unicycle_sine_wave_inputs":
        "Control inputs to the unicycle computed using the proposed controller to track a "
        "sine wave reference trajectory.",
    "unicycle_spiral_inputs":
        "Control inputs to the unicycle computed using the proposed controller to track a "
        "spiral reference trajectory.",
    "bicycle_trajectory":
        "Dynamic bicycle simulated to follow two reference trajectories (sine wave on the "
        "left and spiral on the right). The reference trajectories are plotted in red, while "
        "the trajectory of the rear axle of the bicycle are in blue. Arrows show the heading "
        "of the bicycle at 1 second time intervals.",
    "bicycle_sine_wave_inputs":
        "Control inputs to the bicycle computed using the proposed controller to track a "
        "sine wave reference trajectory.",
    "bicycle_spiral_inputs":
        "Control inputs to the bicycle computed using the proposed controller to track a "
        "spiral reference trajectory.",
    "bicycle_sine_wave_extra":
        "Velocity and heading of bicycle while tracking the sine wave reference trajectory.",
    "bicycle_spiral_extra":
        "Velocity and heading of bicycle while tracking the spiral reference trajectory.",
}
"""The §V figures: \\label{fig:...} and \\caption{...} of the paper's source, in its order."""
PAPER_LABELS = list(PAPER_CAPTIONS)


@pytest.fixture(scope="module")
def runs():
    return figures.simulate_scenarios(t_final=FAST)


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def _line(ax, label):
    matches = [line for line in ax.lines if line.get_label() == label]
    assert len(matches) == 1, [line.get_label() for line in ax.lines]
    return matches[0]


def test_registry_follows_the_paper():
    assert [f.name for f in figures.FIGURES] == PAPER_LABELS
    assert [f.label for f in figures.FIGURES] == ["fig-" + name.replace("_", "-")
                                                  for name in PAPER_LABELS]
    for paper_figure in figures.FIGURES:
        assert paper_figure.caption == PAPER_CAPTIONS[paper_figure.name]     # verbatim
        assert figures.get_figure(paper_figure.name) is paper_figure
    # the runs each figure draws: both references for a trajectory figure, else the one named
    for name in PAPER_LABELS:
        model = name.split("_")[0]
        expected = ((f"{model}-sine", f"{model}-spiral") if name.endswith("trajectory")
                    else (f"{model}-{'sine' if '_sine_' in name else 'spiral'}",))
        assert figures.get_figure(name).scenarios == expected
    assert [f.name for f in figures.figures_of("bicycle")] == PAPER_LABELS[3:]
    assert [f.name for f in figures.figures_of("unicycle")] == PAPER_LABELS[:3]


def test_scenarios_have_the_paper_parameters():
    """§V: α, T, dt, 100 s, θ0 = π/2 and the starts; v0 = 1, δ0 = a0 = 0 are our choices."""
    expected = {"unicycle": (100.0, 0.02), "bicycle": (30.0, 0.8)}
    ours = {"unicycle": {"v0": 1.0}, "bicycle": {"v0": 1.0, "delta0": 0.0, "a0": 0.0}}
    assert set(figures.SCENARIOS) == {"unicycle-sine", "unicycle-spiral", "bicycle-sine",
                                      "bicycle-spiral"}
    for scenario in figures.SCENARIOS.values():
        assert (scenario.alpha, scenario.T) == expected[scenario.model]
        assert (scenario.dt, scenario.t_final, scenario.controller) == (1e-3, 100.0, "flat")
        start = (12.0, -4.0) if scenario.reference == "sine" else (-12.0, -13.0)
        assert scenario.initial() == pytest.approx(
            {"px0": start[0], "py0": start[1], "theta0": math.pi / 2} | ours[scenario.model])
    assert figures.OUR_CHOICES == ours["bicycle"]


def test_scenario_runs_use_the_scenario(runs):
    run = runs["bicycle-spiral"]
    assert (run.alpha, run.T, run.dt, run.method, run.controller) == (30.0, 0.8, 1e-3, "euler",
                                                                      "flat")
    assert run.t[-1] == pytest.approx(FAST)
    assert run.z[0] == pytest.approx([-12.0, -13.0, math.pi / 2, 1.0, 0.0, 0.0])


@pytest.mark.parametrize("t_final, arrows", [(FAST, 4), (2.9995, 3), (0.5, 1)])
def test_whole_seconds(t_final, arrows):
    t = np.arange(round(t_final / 1e-3) + 1) * 1e-3
    marks = plotting.whole_seconds(t)
    assert len(marks) == arrows
    assert np.allclose(t[marks], np.arange(arrows))


@pytest.mark.parametrize("name", ["unicycle_trajectory", "bicycle_trajectory"])
def test_trajectory_data_are_the_simulation(runs, name):
    paper_figure = figures.get_figure(name)
    fig = paper_figure.make(runs)
    panels = [ax for ax in fig.axes if ax.lines]
    assert len(panels) == 2
    for ax, scenario, title in zip(panels, paper_figure.scenarios, ["(a) sine wave", "(b) spiral"],
                                   strict=True):
        run = runs[scenario]
        assert ax.get_title() == title
        reference = _line(ax, "reference $r(t)$")
        vehicle = [line for line in ax.lines if line.get_label().endswith("$(p_x, p_y)$")]
        assert len(vehicle) == 1
        assert reference.get_color() == plotting.REFERENCE
        assert vehicle[0].get_color() == plotting.SYSTEM
        assert np.array_equal(reference.get_xydata(), run.r)
        assert np.array_equal(vehicle[0].get_xydata()[:, 0], run.state("px"))
        assert np.array_equal(vehicle[0].get_xydata()[:, 1], run.state("py"))
        (quiver,) = [c for c in ax.collections if isinstance(c, Quiver)]
        whole = math.floor(run.t[-1] + 1e-9) + 1          # t = 0, 1, …, 3 s
        assert quiver.N == whole == 4
        seconds = np.round(np.arange(whole) / run.dt).astype(int)
        assert np.allclose(quiver.X, run.state("px")[seconds])
        assert np.allclose(quiver.Y, run.state("py")[seconds])
        drawn = np.arctan2(quiver.V, quiver.U)
        assert np.allclose(np.exp(1j * drawn), np.exp(1j * run.state("theta")[seconds]))


def test_input_figures_plot_the_inputs(runs):
    for name, scenario, inputs in [("unicycle_sine_wave_inputs", "unicycle-sine", ["v", "omega"]),
                                   ("bicycle_spiral_inputs", "bicycle-spiral",
                                    ["a", "omega_delta"])]:
        fig = figures.get_figure(name).make(runs)
        run = runs[scenario]
        axes = np.array(fig.axes).reshape(2, 2)
        # the left column's title states the seconds it shows: "first 1 s (symlog)"
        shown = float(axes[0, 0].get_title().split()[1])
        early_times = run.t[run.t <= shown]
        assert len(early_times) > 1
        for row, input_name in zip(axes, inputs, strict=True):
            assert row[0].get_ylabel() == plotting.LABELS[input_name]
            (whole,) = row[1].lines
            assert np.array_equal(whole.get_xdata(), run.t)
            assert np.array_equal(whole.get_ydata(), run.input(input_name))
            (early,) = row[0].lines
            assert np.array_equal(early.get_xdata(), early_times)
            assert np.array_equal(early.get_ydata(), run.input(input_name)[:len(early_times)])


def test_extra_figures_plot_velocity_and_heading(runs):
    fig = figures.get_figure("bicycle_sine_wave_extra").make(runs)
    run = runs["bicycle-sine"]
    axes = np.array(fig.axes).reshape(2, 2)
    assert np.array_equal(axes[0, 1].lines[0].get_ydata(), run.state("v"))
    assert np.array_equal(axes[1, 1].lines[0].get_ydata(), run.state("theta"))


def test_tracking_error_helper(runs):
    fig, ax = plotting.figure()
    run = runs["unicycle-sine"]
    line = plotting.plot_tracking_error(ax, run)
    assert ax.get_yscale() == "log" and ax.get_xscale() == "log"
    assert np.array_equal(line.get_xdata(), run.t[1:])          # t = 0 has no place on a log axis
    assert np.array_equal(line.get_ydata(), run.error[1:])
    assert "Euler" in line.get_label()                           # the run's method, named
    relabelled = plotting.plot_tracking_error(ax, run, label="mine")
    assert relabelled.get_label() == "mine"


def test_write_all_writes_every_figure(tmp_path, runs):
    """Every figure in every format; the scenarios not given as runs are simulated first."""
    given = {name: runs[name] for name in ("unicycle-sine", "unicycle-spiral")}
    simulated = [name for name in figures.SCENARIOS if name not in given]
    events = []
    paths = figures.write_all(tmp_path / "out", runs=given, t_final=1.0,
                              progress=lambda *event: events.append(event))
    assert len(paths) == 2 * len(PAPER_LABELS)
    assert sorted(p.name for p in paths) == sorted(f"{name}.{ext}" for name in PAPER_LABELS
                                                   for ext in ("png", "pdf"))
    for path in paths:
        data = path.read_bytes()
        assert len(data) > 5000, path
        assert data.startswith(b"%PDF" if path.suffix == ".pdf" else b"\x89PNG"), path
    total = len(simulated) + len(PAPER_LABELS)
    assert [done for done, _, _ in events] == list(range(1, total + 1))
    assert {count for _, count, _ in events} == {total}
    assert [message for _, _, message in events[:len(simulated)]] == [
        f"simulated {name}" for name in simulated]
    assert plt.get_fignums() == []                    # every figure closed after saving


@pytest.mark.parametrize("call, parameter, mentioned", [
    (lambda runs, path: figures.get_figure("unicycle_sine"), "figure", "unicycle_sine"),
    (lambda runs, path: figures.get_figure("bicycle_trajectory").make(
        {"bicycle-sine": runs["bicycle-sine"]}), "runs", "bicycle-spiral"),
    (lambda runs, path: figures.write_all(path, formats=("../png",), runs=runs), "formats",
     "../png"),
    (lambda runs, path: figures.write_all(path, formats=(), runs=runs), "formats", "()"),
    (lambda runs, path: figures.write_all(path, t_final=-1.0, runs=runs), "t_final", "-1.0"),
    (lambda runs, path: figures.simulate_scenarios(["car-sine"]), "names", "car-sine"),
])
def test_errors_name_the_parameter(runs, tmp_path, call, parameter, mentioned):
    """ParameterError with .parameter set; the message repeats the bad value."""
    with pytest.raises(ParameterError) as caught:
        call(runs, tmp_path)
    assert caught.value.parameter == parameter
    assert str(caught.value).startswith(f"{parameter}: ") and mentioned in str(caught.value)
    assert list(tmp_path.iterdir()) == []                       # nothing written on an error
