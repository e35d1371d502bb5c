"""The command line (flatnr.cli): in process through ``main(argv)``, once as
``python -m flatnr``.

Fast mode: the paper runs to 100 s; these runs stop at t_final = 2 s (21 s for the
max-error window over [20, t_final]) so that the file runs in a few seconds.
"""

import errno
import json
import math
import os
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from flatnr.model import initial_keyword

import flatnr
from flatnr import cli
from flatnr.cli import csv_format, initial, plots
from flatnr.cli import simulate as simulate_command
from flatnr.system import expressions

SHORT = "2"
"""The horizon of the fast runs (s)."""
TINY = "0.05"
"""The horizon of the runs whose numbers do not matter (s)."""
ROOT = Path(__file__).resolve().parents[1]


def run(capsys, *argv):
    """``main(argv)``: the exit status, stdout and stderr."""
    status = cli.main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def assert_one_line_error(status, out, err, *names):
    """Status 2, nothing on stdout, one line ``flatnr: error: …`` naming ``names``."""
    assert (status, out) == (2, ""), err
    assert err.startswith("flatnr: error: ") and err.endswith("\n"), err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for name in names:
        assert name in err, err


def files_in(directory):
    """Every file and directory under ``directory`` (relative), temporary ones included."""
    return sorted(str(path.relative_to(directory)) for path in Path(directory).rglob("*"))


@pytest.fixture
def no_simulation(monkeypatch):
    """Make the simulation fail loudly: a check that must come first is seen to."""
    def simulate(*args, **kwargs):
        raise AssertionError("simulated before checking the arguments")

    monkeypatch.setattr(simulate_command, "simulate", simulate)


@pytest.mark.parametrize("argv, model, reference, initial", [
    (["unicycle", "sine"], "unicycle", "sine", {}),
    (["bicycle", "spiral", "--px0", "-11", "--delta0", "0.1", "--a0", "0.5"], "bicycle",
     "spiral", {"px0": -11.0, "delta0": 0.1, "a0": 0.5}),
])
def test_json_summary_matches_simulate(capsys, argv, model, reference, initial):
    """--json: the paper's α, T (from the model), dt, controller and method by default, the
    initial state, the final error of an independent simulate() call; no window < 20 s."""
    status, out, err = run(capsys, "simulate", *argv, "--t-final", SHORT, "--json")
    assert (status, err) == (0, "")
    document = json.loads(out)
    chosen = flatnr.paper.setting(model)
    expected = flatnr.simulate(model, reference, chosen.alpha, chosen.T, t_final=float(SHORT),
                               **initial)
    assert document["model"] == model and document["reference"] == reference
    assert document["parameters"] == {
        "alpha": chosen.alpha, "T": chosen.T, "dt": 1e-3, "t_final": 2.0,
        "controller": "flat", "method": "euler",
        "initial_state": dict(zip(expected.z_names, expected.z[0].tolist(), strict=True))}
    for key, value in initial.items():
        assert document["parameters"]["initial_state"][key[:-1]] == value
    assert document["final_error"] == expected.error[-1]
    assert document["max_error_after_20s"] is None
    assert document["wall_time_s"] > 0


def test_options_and_max_error_window(capsys):
    """--alpha, --T, --dt, --controller, --method reach simulate(); the maximum error is
    taken over [20, t_final]."""
    status, out, _ = run(capsys, "simulate", "unicycle", "spiral", "--alpha", "50", "--T",
                         "0.05", "--dt", "2e-3", "--t-final", "21", "--controller", "direct",
                         "--json")
    assert status == 0
    document = json.loads(out)
    expected = flatnr.simulate("unicycle", "spiral", 50.0, 0.05, dt=2e-3, t_final=21.0,
                               controller="direct")
    assert document["parameters"] | {"initial_state": None} == {
        "alpha": 50.0, "T": 0.05, "dt": 2e-3, "t_final": 21.0, "controller": "direct",
        "method": "euler", "initial_state": None}
    assert document["max_error_after_20s"] == expected.error[expected.t >= 20].max()
    assert document["final_error"] == expected.error[-1]


def test_human_summary(capsys):
    """Without --json: a few lines naming the run and its errors, not JSON."""
    status, out, err = run(capsys, "simulate", "unicycle", "sine", "--t-final", SHORT)
    assert (status, err) == (0, "")
    assert out.startswith("unicycle tracking the sine: alpha = 100, T = 0.02")
    assert "final error" in out and "n/a (t_final < 20 s)" in out
    assert len(out.splitlines()) <= 5


@pytest.mark.parametrize("model", ["unicycle", "bicycle"])
def test_csv(capsys, tmp_path, model):
    """--csv: header t, states, inputs (an input that is a state of z once), rx, ry,
    error; one row per step plus the start; the columns are the simulation's arrays,
    exactly."""
    path = tmp_path / "run.csv"
    assert run(capsys, "simulate", model, "sine", "--t-final", SHORT, "--csv", str(path))[0] == 0
    chosen = flatnr.paper.setting(model)
    expected = flatnr.simulate(model, "sine", chosen.alpha, chosen.T, t_final=float(SHORT))
    header = path.read_text().splitlines()[0].split(",")
    inputs = [name for name in expected.input_names if name not in expected.z_names]
    assert header == ["t", *expected.z_names, *inputs, "rx", "ry", "error"]
    assert header == {"unicycle": ["t", "px", "py", "theta", "v", "omega", "rx", "ry", "error"],
                      "bicycle": ["t", "px", "py", "theta", "v", "delta", "a", "omega_delta",
                                  "rx", "ry", "error"]}[model]
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert data.shape == (round(float(SHORT) / 1e-3) + 1, len(header))
    table = dict(zip(header, data.T, strict=True))
    np.testing.assert_array_equal(table["t"], expected.t)
    for name in expected.z_names:
        np.testing.assert_array_equal(table[name], expected.state(name))
    for name in expected.input_names:
        np.testing.assert_array_equal(table[name], expected.input(name))
    np.testing.assert_array_equal(np.column_stack([table["rx"], table["ry"]]), expected.r)
    np.testing.assert_array_equal(table["error"], expected.error)


def test_csv_of_the_paper_run_reads_back_exactly(capsys, tmp_path):
    """The whole §V bicycle run (100 001 rows): every cell reads back as the API's float,
    bit for bit (Python's float() as the parser)."""
    path = tmp_path / "run.csv"
    assert run(capsys, "simulate", "bicycle", "sine", "--csv", str(path))[0] == 0
    expected = flatnr.simulate("bicycle", "sine", 30.0, 0.8)
    lines = path.read_text().splitlines()
    assert len(lines) == 100_002
    read = np.array([[float(cell) for cell in line.split(",")] for line in lines[1:]])
    table = cli.columns(expected)
    assert lines[0].split(",") == list(table)
    wanted = np.column_stack(list(table.values()))
    assert read.view(np.uint64).tolist() == wanted.view(np.uint64).tolist()


@pytest.mark.parametrize("every", [1, 7, 1000, 5000])
def test_csv_every(capsys, tmp_path, every):
    """--every N: the rows of the samples 0, N, 2N, … (the last only if it is one)."""
    path = tmp_path / "run.csv"
    assert run(capsys, "simulate", "unicycle", "spiral", "--t-final", SHORT, "--csv", str(path),
               "--every", str(every))[0] == 0
    expected = flatnr.simulate("unicycle", "spiral", 100.0, 0.02, t_final=float(SHORT))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    steps = np.arange(0, len(expected.t), every)
    assert len(data) == len(range(0, round(float(SHORT) / 1e-3) + 1, every))
    np.testing.assert_array_equal(data[:, 0], expected.t[steps])
    np.testing.assert_array_equal(data[:, 1], expected.state("px")[steps])
    np.testing.assert_array_equal(data[:, -1], expected.error[steps])


@pytest.mark.parametrize("argv", [
    ["--csv", "X", "--every", "0"], ["--csv", "X", "--every", "-1"],
    ["--csv", "X", "--every", "1.5"], ["--csv", "X", "--every", "x"],
    ["--csv", "X", "--every", ""], ["--every", "2"],
])
def test_csv_every_is_validated(capsys, tmp_path, no_simulation, argv):
    """--every: an integer >= 1, and only with --csv; refused before simulating."""
    argv = [str(tmp_path / "r.csv") if value == "X" else value for value in argv]
    status, out, err = run(capsys, "simulate", "unicycle", "sine", *argv)
    assert_one_line_error(status, out, err, "argument --every")
    assert files_in(tmp_path) == []


def _floats_from_bits(count, seed):
    """``count`` finite floats with uniformly random bit patterns (every exponent)."""
    bits = np.random.default_rng(seed).integers(0, 2**64, size=count, dtype=np.uint64)
    values = bits.view(np.float64)
    return values[np.isfinite(values)]


EDGE_FLOATS = [0.0, -0.0, 5e-324, -5e-324, 2.225073858507201e-308, 2.2250738585072014e-308,
               1.7976931348623157e308, -1.7976931348623157e308, 1e-300, 1e300, 1e16, 1e17,
               9.999999999999998e16, 9.999999999999999e22, 1e23, 0.1, 0.3, 0.1 + 0.2, 1 / 3,
               12.0, -4.0, 0.003, 7 * 0.001, 2.0**52, 2.0**53 + 2, 2.0**-1022, 2.0**-1074,
               math.pi, -math.e, 123456789012345678.0, 0.5, 1e-5, 99999999999999990.0]


@pytest.mark.parametrize("extended", [True, False])
def test_csv_cells_read_back_as_the_same_floats(monkeypatch, extended):
    """format_csv: every float of every exponent (random bit patterns and the edges of
    the decimal and binary ranges) reads back bit for bit with float(); at most 17
    significant digits; rows and columns in order. ``extended=False``: the portable
    path for a long double without a 64-bit significand."""
    monkeypatch.setattr(csv_format, "_EXTENDED", extended)
    values = np.concatenate([EDGE_FLOATS, -np.array(EDGE_FLOATS),
                             _floats_from_bits(30_000 if extended else 3_000, 1),
                             np.random.default_rng(2).standard_normal(10_000) * 10.0,
                             np.arange(10_000) * 1e-3])
    values = values[:len(values) // 3 * 3]
    table = {"a": values[0::3], "b": values[1::3], "c": values[2::3]}
    lines = cli.format_csv(table).decode("ascii").splitlines()
    assert lines[0] == "a,b,c" and len(lines) == len(values) // 3 + 1
    cells = [cell for line in lines[1:] for cell in line.split(",")]
    assert [struct.pack("<d", float(cell)) for cell in cells] == [
        struct.pack("<d", value) for value in np.column_stack(list(table.values())).ravel()]
    for cell in cells:
        mantissa = cell.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
        assert len(mantissa) <= 17, cell


def test_csv_cells_drop_trailing_zeros():
    """A float whose correctly rounded 17-digit decimal ends in zeros is written without
    them; 1e300's does not (the float is 1.00000000000000005e300)."""
    text = cli.format_csv({"x": [0.0, -0.0, 12.0, 0.5, 1e-3, -4.0, 1e300, 0.25]}).decode()
    assert text.splitlines() == ["x", "0", "-0", "1.2e+01", "5e-01", "1e-03", "-4e+00",
                                 "1.0000000000000001e+300", "2.5e-01"]


def test_plot_writes_png(capsys, tmp_path):
    """--plot: a non-empty PNG, also without a suffix (the file named, not name.png)."""
    for name in ("trajectory.png", "trajectory"):
        path = tmp_path / name
        assert run(capsys, "simulate", "bicycle", "sine", "--t-final", SHORT, "--plot",
                   str(path))[0] == 0
        assert path.read_bytes().startswith(b"\x89PNG\r\n\x1a\n") and path.stat().st_size > 1000
    assert files_in(tmp_path) == ["trajectory", "trajectory.png"]


def test_plot_format_from_suffix(capsys, tmp_path):
    """--plot run.pdf and run.svg: the format of the suffix."""
    for name, magic in (("run.pdf", b"%PDF"), ("run.SVG", b"<?xml")):
        assert run(capsys, "simulate", "unicycle", "sine", "--t-final", TINY, "--plot",
                   str(tmp_path / name))[0] == 0
        assert (tmp_path / name).read_bytes().startswith(magic)


def test_drawn_samples_stay_within_a_pixel():
    """The trajectory figure draws a few thousand of the 20 001 samples: the first, the
    last, every whole second, and every dropped sample lies within 1/DRAWN of the
    figure's extent of the chord between the drawn samples around it (its distance to
    the segment, computed here), for the vehicle and the reference."""
    result = flatnr.simulate("bicycle", "sine", 30.0, 0.8, t_final=20.0)
    index = cli.drawn_samples(result)
    assert len(index) < len(result.t) / 2
    assert {0, len(result.t) - 1} | set(range(0, len(result.t), 1000)) <= set(index.tolist())
    paths = [np.column_stack([result.state("px"), result.state("py")]), result.r]
    span = np.ptp(np.concatenate(paths), axis=0).max()
    after = np.searchsorted(index, np.arange(len(result.t)))
    before = np.clip(after - 1, 0, None)
    after = np.clip(after, 0, len(index) - 1)
    for path in paths:
        a, b = path[index[before]], path[index[after]]
        chord = b - a
        length = np.maximum(np.einsum("ij,ij->i", chord, chord), 1e-300)
        s = np.clip(np.einsum("ij,ij->i", path - a, chord) / length, 0.0, 1.0)
        distance = np.hypot(*(path - a - s[:, None] * chord).T)
        assert distance.max() <= span / plots.DRAWN


@pytest.mark.parametrize("argv, names", [
    (["unicycle", "sine", "--v0", "0"], ["argument --v0"]),
    (["bicycle", "sine", "--v0", "0"], ["argument --v0"]),
    (["bicycle", "sine", "--delta0", str(np.pi / 2)], ["argument --delta0"]),
    (["unicycle", "sine", "--delta0", "0.1"], ["argument --delta0", "unicycle"]),
    (["unicycle", "sine", "--dt", "0"], ["argument --dt"]),
    (["unicycle", "sine", "--T", "-1"], ["argument --T"]),
    (["unicycle", "sine", "--dt", "0.5"], ["argument --dt"]),
    (["unicycle", "sine", "--alpha", "nan"], ["argument --alpha"]),
    (["unicycle", "sine", "--t-final", "0"], ["argument --t-final"]),
    (["unicycle", "sine", "--t-final", "inf"], ["argument --t-final"]),
    (["unicycle", "sine", "--alpha", "1e6", "--t-final", SHORT], ["diverged", "--alpha 1000000.0"]),
    (["unicycle", "sine", "--dt", "1e-15", "--T", "1e-3"], ["argument --t-final/--dt", "memory"]),
    (["unicycle", "sine", "--t-final", SHORT, "--csv", "/nonexistent/run.csv"],
     ["argument --csv", "run.csv"]),
])
def test_flatnr_errors_are_one_line(capsys, argv, names):
    """ParameterError (named by its option), TrajectoryError (with the run's options), a
    run too large for memory, a bad path: ``flatnr: error: <message>``, status 2."""
    assert_one_line_error(*run(capsys, "simulate", *argv), *names)


def test_zero_step_run_is_refused(capsys):
    """t_final < dt takes no step: refused (by flatnr.simulate), not summarised."""
    status, out, err = run(capsys, "simulate", "bicycle", "spiral", "--dt", "0.1",
                           "--t-final", "0.05")
    assert_one_line_error(status, out, err)
    assert "--t-final" in err or "--dt" in err


@pytest.mark.parametrize("options", [[], ["--json"]])
def test_non_finite_result_is_an_error(capsys, tmp_path, options):
    """--px0 1e308: the first step's controls overflow to inf; that is an error naming the
    run's options, not a summary, and nothing is written."""
    status, out, err = run(capsys, "simulate", "unicycle", "sine", "--px0", "1e308",
                           "--t-final", TINY, "--csv", str(tmp_path / "r.csv"), "--plot",
                           str(tmp_path / "r.png"), *options)
    assert_one_line_error(status, out, err, "--px0 1e+308", "became")
    assert files_in(tmp_path) == []


def test_non_finite_sample_anywhere_is_an_error(capsys, monkeypatch):
    """A non-finite input at the last sample (the summary itself finite): an error naming
    the column and the time."""
    real = flatnr.simulate

    def simulate(*args, **kwargs):
        result = real(*args, **kwargs)
        result.inputs[-1, 1] = -np.inf
        return result

    monkeypatch.setattr(simulate_command, "simulate", simulate)
    status, out, err = run(capsys, "simulate", "unicycle", "sine", "--t-final", TINY)
    assert_one_line_error(status, out, err, "omega is -inf at t = 0.05 s", "--t-final 0.05")


@pytest.mark.parametrize("option, value", [
    ("--px0", "-1"), ("--px0", "-1.5"), ("--px0", "-.5"), ("--px0", "-1e3"),
    ("--px0", "-1.2E+1"), ("--px0", "-1.2e1"), ("--py0", "-4e-0"), ("--theta0", "-1_0.5"),
])
def test_negative_numbers_after_a_space(capsys, option, value):
    """A negative number in any notation is the option's value, not an option."""
    status, out, err = run(capsys, "simulate", "unicycle", "sine", option, value, "--t-final",
                           TINY, "--json")
    assert (status, err) == (0, "")
    assert json.loads(out)["parameters"]["initial_state"][option[2:-1]] == float(value)


@pytest.mark.parametrize("option, value", [
    ("--px0", "-inf"), ("--px0", "-INFINITY"), ("--v0", "-nan"), ("--alpha", "-1"),
    ("--T", "-2e-2"), ("--dt", "-1e-3"), ("--t-final", "-.5"),
])
def test_negative_numbers_refused_by_the_value_check(capsys, option, value):
    """A negative or non-finite value the model refuses: one line naming the option."""
    assert_one_line_error(*run(capsys, "simulate", "unicycle", "sine", option, value),
                          f"argument {option}")


@pytest.mark.parametrize("argv, names", [
    (["simulate", "car", "sine"], ["argument model", "'unicycle'", "'bicycle'"]),
    (["simulate", "unicycle", "circle"], ["argument reference", "'sine'", "'spiral'"]),
    (["simulate", "unicycle"], ["reference"]),
    (["simulate", "unicycle", "sine", "--controller", "foo"],
     ["argument --controller", *(f"'{c}'" for c in flatnr.CONTROLLERS)]),
    (["simulate", "unicycle", "sine", "--method", "rk4"],
     ["argument --method", "'euler'", "'accurate'"]),
    (["simulate", "unicycle", "sine", "--alpha", "fast"], ["argument --alpha", "'fast'"]),
    (["simulate", "unicycle", "sine", "--alpha"], ["argument --alpha", "expected one"]),
    (["simulate", "unicycle", "sine", "--foo"], ["--foo"]),
    (["simulate", "unicycle", "sine", "--t", "5"], ["--t"]),
    (["simulate", "unicycle", "sine", "-1e3"], ["-1e3"]),
    (["simulate", "unicycle", "sine", "--oops\nagain\r\u2028"], ["--oops\\nagain\\r\\u2028"]),
    (["figures"], ["outdir"]),
    (["draw"], ["argument COMMAND", "'simulate'", "'figures'", "'bench'"]),
    ([], ["COMMAND"]),
])
def test_argparse_errors(capsys, argv, names):
    """Every argparse error (bad choice with the valid ones, missing argument, bad float,
    unknown or abbreviated option): one line ``flatnr: error: …``, status 2; line breaks
    in an argument are escaped."""
    assert_one_line_error(*run(capsys, *argv), *names)


def _refused_initial_values(model):
    """The initial-value options that flatnr.simulate refuses for ``model`` (asked)."""
    refused = []
    for key in initial.INITIAL:
        try:
            flatnr.simulate(model, "sine", 100.0, 0.5, dt=0.1, t_final=0.1, **{key: 0.3})
        except flatnr.ParameterError as error:
            if "not an initial state" in str(error):
                refused.append(key)
    return refused


def test_help(capsys):
    """--help lists the commands; simulate --help the paper's α and T per model, and per
    model the initial values it takes, which are the ones flatnr.simulate accepts: an
    option only some models take says which ("bicycle only")."""
    status, out, _ = run(capsys, "--help")
    assert status == 0 and all(command in out for command in ("simulate", "figures", "bench"))
    status, out, _ = run(capsys, "simulate", "--help")
    words = " ".join(out.split())
    assert status == 0 and "unicycle 100, bicycle 30" in words
    refused = {name: _refused_initial_values(name) for name in flatnr.paper.MODELS}
    assert refused["unicycle"] == ["delta0", "a0"] and refused["bicycle"] == []
    lines = out.splitlines()
    table = lines[lines.index("initial values per model (any other is refused):") + 1:]
    for name in flatnr.paper.MODELS:
        row = next(line.split() for line in table if line.split()[:1] == [name])
        assert row[1:] == [f"--{key}" for key in initial.INITIAL if key not in refused[name]]
    for key in initial.INITIAL:
        owners = [name for name in flatnr.paper.MODELS if key not in refused[name]]
        options = words[words.index("options:"):]
        entry = options[options.index(f"--{key} X"):].split(" --")[0]
        assert (" and ".join(owners) + " only" in entry) == (len(owners) < len(flatnr.paper.MODELS))
    assert "default: sine 12, spiral -12 (the reference's start)" in words
    assert "initial theta, every model; default: 1.5708" in words


def test_nothing_is_written_by_default(capsys, tmp_path, monkeypatch):
    """Without --csv or --plot, simulate writes no file (here: none in the working
    directory), and the CLI has no default output path."""
    monkeypatch.chdir(tmp_path)
    assert run(capsys, "simulate", "bicycle", "sine", "--t-final", TINY)[0] == 0
    assert files_in(tmp_path) == []
    defaults = cli._parser().parse_args(["simulate", "unicycle", "sine"])
    assert (defaults.csv, defaults.plot, defaults.every) == (None, None, None)


@pytest.mark.parametrize("outputs, names", [
    ({"--csv": "r.csv", "--plot": "nodir/r.png"}, ["argument --plot", "does not exist"]),
    ({"--csv": "nodir/r.csv", "--plot": "r.png"}, ["argument --csv", "does not exist"]),
    ({"--csv": "r.csv/x.csv"}, ["argument --csv", "does not exist"]),
    ({"--plot": "sub"}, ["argument --plot", "is a directory"]),
    ({"--csv": "."}, ["argument --csv", "is a directory"]),
    ({"--csv": ""}, ["argument --csv", "empty"]),
    ({"--csv": "same", "--plot": "same"}, ["argument --plot", "same file as --csv"]),
    ({"--csv": "link.png", "--plot": "sub/../link.png"}, ["same file"]),
    ({"--plot": "r.txt"}, ["argument --plot", "'txt'", "png"]),
    ({"--plot": "r.pgf"}, ["argument --plot", "LaTeX"]),
    ({"--csv": "fifo"}, ["argument --csv", "not a regular file"]),
    ({"--csv": "x" * 300}, ["argument --csv", "File name too long"]),
    ({"--plot": "x" * 252 + ".png"}, ["argument --plot", "File name too long"]),
])
def test_output_paths_are_checked_before_simulating(capsys, tmp_path, no_simulation, outputs,
                                                    names):
    """Every output path is checked first (the simulation is a failing stub here): its
    directory exists, it is not a directory nor a special file, its name fits, the
    figure format is known, the two differ. Nothing is written."""
    (tmp_path / "sub").mkdir()
    os.mkfifo(tmp_path / "fifo")
    before = files_in(tmp_path)
    argv = [value for option, name in outputs.items()
            for value in (option, name if name in ("", ".") else str(tmp_path / name))]
    status, out, err = run(capsys, "simulate", "unicycle", "sine", *argv)
    assert_one_line_error(status, out, err, *names)
    assert files_in(tmp_path) == before


def test_unwritable_directory_is_refused(capsys, tmp_path, no_simulation, monkeypatch):
    """A directory the user may not write to (os.access says so; root may write
    anywhere, so os.access is asked here through a stub)."""
    real = os.access
    monkeypatch.setattr(os, "access", lambda path, mode: Path(path).resolve()
                        != tmp_path.resolve() and real(path, mode))
    status, out, err = run(capsys, "simulate", "unicycle", "sine", "--csv",
                           str(tmp_path / "r.csv"))
    assert_one_line_error(status, out, err, "argument --csv", "not writable")


def test_failed_second_write_leaves_nothing(capsys, tmp_path, monkeypatch):
    """The figure fails after the CSV was written (disk full): no r.csv, no temporary
    file, and a file that was at r.csv before keeps its content."""
    (tmp_path / "old.csv").write_text("old\n")

    def plot(result, stream, format):
        stream.write(b"partial")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(plots, "plot_run", plot)
    for name in ("r.csv", "old.csv"):
        status, out, err = run(capsys, "simulate", "unicycle", "sine", "--t-final", TINY,
                               "--csv", str(tmp_path / name), "--plot", str(tmp_path / "r.png"))
        assert_one_line_error(status, out, err, "argument --plot", "No space left on device")
        assert files_in(tmp_path) == ["old.csv"]
        assert (tmp_path / "old.csv").read_text() == "old\n"


def test_failed_rename_leaves_nothing(capsys, tmp_path, monkeypatch):
    """The second rename fails after the first succeeded: the first file is removed
    again, no temporary file is left."""
    real = os.replace
    calls = []

    def replace(source, target):
        calls.append(target)
        if len(calls) == 2:
            raise OSError(errno.EIO, os.strerror(errno.EIO))
        real(source, target)

    monkeypatch.setattr(os, "replace", replace)
    status, out, err = run(capsys, "simulate", "unicycle", "sine", "--t-final", TINY, "--csv",
                           str(tmp_path / "r.csv"), "--plot", str(tmp_path / "r.png"))
    assert_one_line_error(status, out, err, "argument --plot")
    assert len(calls) == 2 and files_in(tmp_path) == []


def test_written_files_replace_and_have_the_mode_of_a_new_file(capsys, tmp_path):
    """Both files appear together, an existing file is replaced, and the files get the
    mode open() gives a new file (0666 less the umask), not the temporary file's 0600."""
    (tmp_path / "r.csv").write_text("old\n")
    reference = tmp_path / "reference"
    reference.write_text("")
    assert run(capsys, "simulate", "unicycle", "sine", "--t-final", TINY, "--csv",
               str(tmp_path / "r.csv"), "--plot", str(tmp_path / "r.png"))[0] == 0
    assert files_in(tmp_path) == ["r.csv", "r.png", "reference"]
    assert (tmp_path / "r.csv").read_text().startswith("t,px,py")
    for name in ("r.csv", "r.png"):
        assert (tmp_path / name).stat().st_mode == reference.stat().st_mode


def test_bench_runs_and_writes_where_asked(capsys, monkeypatch, tmp_path):
    """bench: the options reach flatnr.bench.run, the table is printed and the JSON written
    to --output (atomically: no temporary file is left)."""
    import flatnr.bench

    calls = []

    def fake_run(repeats, batch_repeats):
        calls.append((repeats, batch_repeats))
        return {"fake": True}

    monkeypatch.setattr(flatnr.bench, "run", fake_run)
    monkeypatch.setattr(flatnr.bench, "table", lambda results: "the table")
    output = tmp_path / "sub" / "b.json"
    status, out, err = run(capsys, "bench", "--repeats", "2", "--batch-repeats", "1",
                           "--output", str(output))
    assert (status, err) == (0, "") and calls == [(2, 1)] and "the table" in out
    assert json.loads(output.read_text()) == {"fake": True}
    assert sorted(p.name for p in output.parent.iterdir()) == ["b.json"]


@pytest.mark.parametrize("option", ["--repeats", "--batch-repeats"])
def test_bench_refuses_zero_repeats(capsys, monkeypatch, tmp_path, option):
    """bench --repeats 0: refused with status 2 naming the option, nothing run."""
    import flatnr.bench

    def run_bench(*args):
        raise AssertionError("the benchmark ran")

    monkeypatch.setattr(flatnr.bench, "run", run_bench)
    status, out, err = run(capsys, "bench", option, "0", "--output", str(tmp_path / "b.json"))
    assert status == 2 and option in err.splitlines()[-1]
    assert files_in(tmp_path) == []


def test_figures_delegates_with_progress(capsys, monkeypatch, tmp_path):
    """figures OUTDIR: flatnr.figures.write_all(OUTDIR, PNG and PDF) with a progress bar on
    stderr (write_all is replaced here: the real figures take about 20 s even at
    --t-final 2)."""
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)   # the bar is drawn on a terminal
    import flatnr.figures

    calls = []

    def write_all(outdir, formats, progress, t_final):
        calls.append((outdir, formats, t_final))
        for done in range(1, 4):
            progress(done, 3, f"figure{done}")
        return [outdir / "a.png", outdir / "a.pdf"]

    monkeypatch.setattr(flatnr.figures, "write_all", write_all)
    for options, t_final in (([], None), (["--t-final", "5"], 5.0)):
        status, out, err = run(capsys, "figures", str(tmp_path / "new"), *options)
        assert (status, out) == (0, f"wrote 2 files to {tmp_path / 'new'}\n")
        assert calls.pop() == (tmp_path / "new", ("png", "pdf"), t_final)
        assert err.count("\r") == 3 and "3/3 figure3" in err and err.endswith("\n")
        assert "[" + "#" * 30 + "]" in err and "[" + "#" * 10 + "." * 20 + "] 1/3" in err


@pytest.mark.parametrize("outdir, names", [("file", ["argument outdir", "not a directory"]),
                                           ("file/sub", ["argument outdir", "not a directory"]),
                                           ("", ["argument outdir"])])
def test_figures_checks_outdir_first(capsys, monkeypatch, tmp_path, outdir, names):
    """figures: an output directory that cannot be one is refused before any figure."""
    import flatnr.figures

    monkeypatch.setattr(flatnr.figures, "write_all", lambda *args, **kwargs: 1 / 0)
    (tmp_path / "file").write_text("")
    status, out, err = run(capsys, "figures", str(tmp_path / outdir) if outdir else "")
    assert_one_line_error(status, out, err, *names)


def test_figures_error_after_the_progress_bar(capsys, monkeypatch, tmp_path):
    """A run that fails half way through the figures: the error on a line of its own
    after the unfinished progress bar."""
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)   # the bar is drawn on a terminal
    import flatnr.figures

    def write_all(outdir, formats, progress, t_final):
        progress(1, 3, "simulated one")
        raise flatnr.TrajectoryError("the closed loop diverged", 1.0, None)

    monkeypatch.setattr(flatnr.figures, "write_all", write_all)
    status, out, err = run(capsys, "figures", str(tmp_path))
    assert (status, out) == (2, "")
    progress, error = err.split("\n")[:2]
    assert progress.startswith("\r[") and "1/3 simulated one" in progress
    assert error.startswith("flatnr: error: the closed loop diverged") and err.count("\n") == 2


def test_figures_t_final_is_checked(capsys, tmp_path):
    """figures --t-final -1: flatnr.figures' check, as one line naming --t-final; the
    output directory is not created."""
    status, out, err = run(capsys, "figures", str(tmp_path / "new"), "--t-final", "-1")
    assert_one_line_error(status, out, err, "argument --t-final")
    assert files_in(tmp_path) == []


def test_initial_keywords_cover_every_model():
    """INITIAL: the initial-value keywords of both models, each once."""
    keys = [initial_keyword(c) for model in flatnr.paper.MODELS.values() for c in model.chain.z]
    assert sorted(initial.INITIAL) == sorted(set(keys)) and len(initial.INITIAL) == len(set(keys))


def test_subprocess(tmp_path):
    """``python -m flatnr simulate … --json``: status 0 and the in-process document; a bad
    argument: status 2 and one line on stderr; the §V bicycle run with --csv and --plot
    end to end."""
    command = [sys.executable, "-m", "flatnr", "simulate", "unicycle", "sine"]
    done = subprocess.run([*command, "--t-final", SHORT, "--json"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert (done.returncode, done.stderr) == (0, "")
    document = json.loads(done.stdout)
    expected = flatnr.simulate("unicycle", "sine", 100.0, 0.02, t_final=float(SHORT))
    assert document["final_error"] == expected.error[-1]
    assert document["parameters"]["initial_state"]["px"] == 12.0
    failed = subprocess.run([*command, "--v0", "0"], cwd=ROOT, capture_output=True, text=True,
                            timeout=120)
    assert (failed.returncode, failed.stdout) == (2, "")
    assert failed.stderr.startswith("flatnr: error: argument --v0: ")
    assert failed.stderr.count("\n") == 1
    whole = subprocess.run([sys.executable, "-m", "flatnr", "simulate", "bicycle", "sine",
                            "--csv", "F", "--plot", "G"], cwd=tmp_path, capture_output=True,
                           text=True, timeout=300)
    assert (whole.returncode, whole.stderr) == (0, "")
    assert files_in(tmp_path) == ["F", "G"]
    assert len((tmp_path / "F").read_text().splitlines()) == 100_002


def test_cache_shows_and_clears(capsys, monkeypatch, tmp_path):
    """``cache`` names the directory and its size; ``cache --clear`` empties it."""
    monkeypatch.setenv("FLATNR_CACHE", str(tmp_path / "cache"))
    from flatnr import cache

    cache.store(b"x" * 2048, "bin")
    status, out, err = run(capsys, "cache")
    assert status == 0 and err == "" and str(tmp_path / "cache") in out and "1 files" in out
    status, out, err = run(capsys, "cache", "--clear")
    assert status == 0 and "removed 1 files" in out and not (tmp_path / "cache").exists()


def test_bench_refuses_record_with_output(capsys, monkeypatch, tmp_path):
    import flatnr.bench

    monkeypatch.setattr(flatnr.bench, "run", lambda *a: (_ for _ in ()).throw(AssertionError))
    status, out, err = run(capsys, "bench", "--record", "--output", str(tmp_path / "x.json"))
    assert_one_line_error(status, out, err, "--output", "--record")
    assert files_in(tmp_path) == []


POINT_MASS = '''"""A planar point mass (a double integrator per axis), declared with its Φ."""
import sympy as sp

import flatnr
from flatnr.symbols import flat_output_derivatives

p_x, p_y, v_x, v_y, a_x, a_y = sp.symbols("p_x p_y v_x v_y a_x a_y", real=True)
(y_1, y_2), (dy_1, dy_2), (ddy_1, ddy_2) = flat_output_derivatives(2, 2)
model = flatnr.FlatModel(
    "point mass", states=(p_x, p_y, v_x, v_y), inputs=(a_x, a_y),
    dynamics=(v_x, v_y, a_x, a_y), flat_output=(p_x, p_y),
    parametrisation={p_x: y_1, p_y: y_2, v_x: dy_1, v_y: dy_2, a_x: ddy_1, a_y: ddy_2})
not_a_model = 42
'''
"""A model file as a researcher writes it (the ``point_mass`` fixture's declaration)."""
LINE = '''"""A double integrator on a line: a flat output of one component."""
import sympy as sp

import flatnr
from flatnr.symbols import flat_output_derivatives

q, w, u_q = sp.symbols("q w u_q", real=True)
((y_1,), (dy_1,), (ddy_1,)) = flat_output_derivatives(1, 2)
model = flatnr.FlatModel("line", states=(q, w), inputs=(u_q,), dynamics=(w, u_q),
                         flat_output=(q,), parametrisation={q: y_1, w: dy_1, u_q: ddy_1})
'''
CIRCLE = "20*cos(t/4), 20*sin(t/4)"
"""An expression reference for the point mass."""
POINT_MASS_RUN = ["--alpha", "10", "--T", "0.5", "--initial", "px0=20", "--initial", "py0=-1.5",
                  "--initial", "vx0=0", "--initial", "vy0=5", "--t-final", SHORT]
"""The options of a point-mass run: α, T and every initial value."""


def circle():
    """CIRCLE built with sympy directly (the oracle of the parsed text)."""
    import sympy as sp

    return flatnr.Reference.from_expressions([20 * sp.cos(flatnr.t / 4),
                                              20 * sp.sin(flatnr.t / 4)])


def test_model_file_end_to_end(capsys, tmp_path, point_mass):
    """``simulate FILE.py:NAME "expr, expr"`` with --initial, --csv and --plot: the CSV's
    columns and final error are those of flatnr.simulate on the fixture's own declaration
    and a reference built with sympy (an independent path through the API); the file's
    folder is not left on sys.path and no bytecode is written beside it."""
    (tmp_path / "mass.py").write_text(POINT_MASS)
    csv, png = tmp_path / "run.csv", tmp_path / "run.png"
    before = list(sys.path)
    status, out, err = run(capsys, "simulate", f"{tmp_path / 'mass.py'}:model", CIRCLE,
                           *POINT_MASS_RUN, "--csv", str(csv), "--plot", str(png), "--json")
    assert (status, err) == (0, "")
    assert sys.path == before and files_in(tmp_path) == ["mass.py", "run.csv", "run.png"]
    expected = flatnr.simulate(point_mass, circle(), 10.0, 0.5, t_final=float(SHORT), px0=20.0,
                               py0=-1.5, vx0=0.0, vy0=5.0)
    lines = csv.read_text().splitlines()
    assert lines[0] == "t,px,py,vx,vy,a_x,a_y,rx,ry,error"
    assert len(lines) == len(expected.t) + 1
    assert float(lines[-1].split(",")[-1]) == expected.error[-1]
    assert [float(cell) for cell in lines[1].split(",")[1:5]] == [20.0, -1.5, 0.0, 5.0]
    document = json.loads(out)
    assert (document["model"], document["reference"]) == ("point mass", CIRCLE)
    assert document["final_error"] == expected.error[-1]
    assert png.read_bytes().startswith(b"\x89PNG") and png.stat().st_size > 1000


def test_module_form_in_a_subprocess(tmp_path, point_mass):
    """``simulate package.module:NAME`` with the package's folder on PYTHONPATH, in a new
    process: the final error of flatnr.simulate in this one."""
    package = tmp_path / "lab"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "models.py").write_text(POINT_MASS)
    environment = os.environ | {"PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}
    done = subprocess.run([sys.executable, "-m", "flatnr", "simulate", "lab.models:model",
                           CIRCLE, *POINT_MASS_RUN, "--json"], cwd=tmp_path, env=environment,
                          capture_output=True, text=True, timeout=300)
    assert (done.returncode, done.stderr) == (0, "")
    expected = flatnr.simulate(point_mass, circle(), 10.0, 0.5, t_final=float(SHORT), px0=20.0,
                               py0=-1.5, vx0=0.0, vy0=5.0)
    assert json.loads(done.stdout)["final_error"] == expected.error[-1]
    missing = subprocess.run([sys.executable, "-m", "flatnr", "simulate", "lab.nothing:model",
                              CIRCLE], cwd=tmp_path, env=environment, capture_output=True,
                             text=True, timeout=300)
    assert (missing.returncode, missing.stdout) == (2, "")
    assert missing.stderr.startswith("flatnr: error: argument model: no module named "
                                     "'lab.nothing'") and missing.stderr.count("\n") == 1


@pytest.mark.parametrize("model, names", [
    ("missing.py:model", ["argument model", "no Python file", "missing.py"]),
    ("mass.py:nothing", ["argument model", "no 'nothing'", "its FlatModels: model"]),
    ("mass.py:not_a_model", ["argument model", "is a int", "not a flatnr.FlatModel"]),
    ("mass.py:sp", ["argument model", "is a module"]),
    ("broken.py:model", ["argument model", "importing", "SyntaxError", "fix the module"]),
    ("raising.py:model", ["argument model", "importing", "ZeroDivisionError"]),
    ("exiting.py:model", ["argument model", "importing", "SystemExit"]),
    ("no_such_module_here:model", ["argument model", "no module named", "PYTHONPATH"]),
    ("json:loads", ["argument model", "is a function", "not a flatnr.FlatModel"]),
    ("a b:c", ["argument model", "not FILE.py:NAME"]),
    ("mass.py", ["argument model", "unknown model", "FILE.py:NAME"]),
    ("mass.py:", ["argument model", "unknown model"]),
    ("", ["argument model", "unknown model"]),
])
def test_model_errors_are_one_line(capsys, tmp_path, monkeypatch, no_simulation, model, names):
    """A model that cannot be had: one line naming ``model`` and what to give instead;
    nothing is written, sys.path and sys.modules keep no trace of a failed file."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mass.py").write_text(POINT_MASS)
    (tmp_path / "broken.py").write_text("model = (\n")
    (tmp_path / "raising.py").write_text("model = 1 / 0\n")
    (tmp_path / "exiting.py").write_text("raise SystemExit(3)\n")
    before, modules = files_in(tmp_path), set(sys.modules)
    paths = list(sys.path)
    status, out, err = run(capsys, "simulate", model, CIRCLE, "--csv", str(tmp_path / "r.csv"))
    assert_one_line_error(status, out, err, *names)
    assert files_in(tmp_path) == before and sys.path == paths
    assert not any(name.startswith("flatnr_model_") for name in set(sys.modules) - modules
                   if name.endswith(("broken", "raising", "exiting")))


@pytest.mark.parametrize("text", [
    "__import__('os').system('touch X')", "().__class__", "open('f')", "open('f', 'w'), t",
    "t.__class__", "sin.__globals__", "(lambda: 1)(), t", "lambda t: t", "'t', t", "b'x'",
    "x, t", "Symbol('X'), t", "Integer(2)*t, t", "__builtins__", "globals(), t",
    "exec('open(1)'), t", "eval('t'), t", "[t, t]", "{t}", "t if t else t, t", "sin(t, x=1), t",
    "sin(*[t]), t", "1j*t, t", "True, t", "None", "t[0], t", "t % 2, t", "t // 2, t", "t @ t",
    "-t < t, t", "(t := 1), t", "sin, t", "t^2, t", "f'{t}', t", "..., t", "((t, t), t)",
    "t; import os", "import os", "t\n, t", "", "  ", "circle", "(2*t)**(10**9), t",
    "9**9**9, t", "1e400*t, t", "10**400, t", "t**(1e3 + 1), t", "exp(10**3)**10, t",
    "(" * 300 + "t" + ")" * 300 + ", t", "t" + "+t" * 6000, "log(0), t", "1/0, t",
    "sqrt(-1)*t, t", "t, t, t", "t",
])
def test_references_refused_without_evaluation(capsys, tmp_path, monkeypatch, text):
    """An expression reference that is not numbers, t, pi, E, arithmetic and the elementary
    functions (or is too large, or not finite, or has the wrong count): one line naming
    ``reference``; nothing happened (no file appeared in the working directory), and for
    anything that is not arithmetic on the allowed names sympy's parse_expr was not even
    called."""
    monkeypatch.chdir(tmp_path)
    real = expressions.parse_expr
    parsed = []

    def parse_expr(*args, **kwargs):
        parsed.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(expressions, "parse_expr", parse_expr)
    monkeypatch.setattr(simulate_command, "simulate", lambda *a, **k: pytest.fail("simulated"))
    assert_one_line_error(*run(capsys, "simulate", "unicycle", text), "argument reference")
    assert files_in(tmp_path) == []
    allowed = ("log(0), t", "1/0, t", "sqrt(-1)*t, t", "t, t, t", "t")
    assert (parsed != []) == (text in allowed), parsed


@pytest.mark.parametrize("text", [
    "t/5, 10*sin(2*pi*t/50)", "  t/5 , 10*sin(2*pi*t/50) ", "(t/5, 10*sin(2*pi*t/50))",
    "0.2*t, 10*sin(pi*t/25)", "t/5, +10*sin(2*pi*t/50)",
])
def test_expression_reference_is_the_sine(capsys, text):
    """The §V sine written out and started at its paper start by --initial (and --py0): the
    run of the built-in sine, bit for bit when sympy reads the same expressions."""
    status, out, err = run(capsys, "simulate", "unicycle", text, "--initial", "px0=12",
                           "--py0", "-4", "--t-final", SHORT, "--json")
    assert (status, err) == (0, "")
    expected = flatnr.simulate("unicycle", "sine", 100.0, 0.02, t_final=float(SHORT))
    if cli.parse_reference(text).expressions == flatnr.sine().expressions:
        assert json.loads(out)["final_error"] == expected.error[-1]
    else:
        assert json.loads(out)["final_error"] == pytest.approx(expected.error[-1], rel=1e-9)
    assert json.loads(out)["reference"] == text.strip()


@pytest.mark.parametrize("text, expressions", [
    ("20*cos(t/4), 20*sin(t/4)", "20*cos(t/4), 20*sin(t/4)"),
    ("exp(-t)*atan2(1, t) + Abs(t - 3), log(t + 1, 2) - sqrt(E)", "exp(-t)*atan2(1, t) + "
     "Abs(t - 3), log(t + 1)/log(2) - sqrt(E)"),
    ("1e-3*t**2 - 2.5, cot(t + 1) + sec(t) + csc(t + 2) + asinh(t) + tanh(t)",
     "Float('1e-3')*t**2 - Float('2.5'), cot(t + 1) + sec(t) + csc(t + 2) + asinh(t) + tanh(t)"),
    ("-(t), 1_000 + 0x10", "-t, 1016"),
])
def test_parsed_expressions_equal_sympys(text, expressions):
    """parse_reference gives the expressions sympy's own sympify reads (the oracle), in the
    real symbol flatnr.t."""
    import sympy as sp

    parsed = cli.parse_reference(text)
    expected = sp.Matrix(sp.sympify(expressions, locals={"t": flatnr.t}))
    assert (parsed.expressions - expected).applyfunc(sp.simplify) == sp.zeros(2, 1)
    assert parsed.expressions.free_symbols == {flatnr.t}


@pytest.mark.parametrize("argv, names", [
    (["t"], ["argument reference", "1 expression", "2 components", "give 2"]),
    ([CIRCLE, "--T", "0.5"], ["argument --alpha", "required", "point mass"]),
    ([CIRCLE, "--alpha", "10"], ["argument --T", "required", "point mass"]),
    ([CIRCLE, "--alpha", "10", "--T", "0.5"], ["argument --px0", "has no start"]),
    ([CIRCLE, "--alpha", "10", "--T", "0.5", "--initial", "px0=1", "--initial", "py0=2"],
     ["argument --initial vx0", "no default"]),
    ([CIRCLE, *POINT_MASS_RUN, "--initial", "theta0=1"],
     ["argument --initial theta0", "not an initial state of the point mass", "vy0"]),
    ([CIRCLE, *POINT_MASS_RUN, "--theta0", "1"], ["argument --theta0", "not an initial state"]),
    ([CIRCLE, *POINT_MASS_RUN, "--initial", "vx0=nan"], ["argument --initial vx0", "finite"]),
    ([CIRCLE, *POINT_MASS_RUN, "--px0", "1"], ["argument --initial", "px0", "once"]),
    ([CIRCLE, *POINT_MASS_RUN, "--initial", "vx0"], ["argument --initial", "NAME=VALUE"]),
    ([CIRCLE, *POINT_MASS_RUN, "--initial", "=1"], ["argument --initial", "NAME=VALUE"]),
    ([CIRCLE, *POINT_MASS_RUN, "--initial", "vx0=fast"], ["argument --initial", "'vx0=fast'"]),
    ([CIRCLE, *POINT_MASS_RUN, "--controller", "paper"], ["argument --controller"]),
])
def test_own_model_errors_are_one_line(capsys, tmp_path, argv, names):
    """A model file's run with a wrong reference count, without α or T, with a missing,
    unknown, bad or twice-given initial value: one line naming the option the user gave
    (``--initial vx0``, or the built-in flag)."""
    (tmp_path / "mass.py").write_text(POINT_MASS)
    status, out, err = run(capsys, "simulate", f"{tmp_path / 'mass.py'}:model", *argv)
    assert_one_line_error(status, out, err, *names)


def test_one_component_model(capsys, tmp_path):
    """A flat output of one component with --plot (which draws y(t) against r(t)): an error
    without a start names ``--initial q0`` (no flag of its own), and no figure is written."""
    (tmp_path / "line.py").write_text(LINE)
    model = f"{tmp_path / 'line.py'}:model"
    status, out, err = run(capsys, "simulate", model, "sin(t)", "--alpha", "10", "--T", "0.5",
                           "--plot", str(tmp_path / "r.png"))
    assert_one_line_error(status, out, err, "argument --initial q0", "has no start")
    assert files_in(tmp_path) == ["line.py"]


def test_one_component_model_runs(capsys, tmp_path):
    """The line model: --initial q0 is asked for by that name; its CSV has the reference
    column r1, the run's final error is flatnr.simulate's."""
    import sympy as sp

    (tmp_path / "line.py").write_text(LINE)
    model = f"{tmp_path / 'line.py'}:model"
    options = ["--alpha", "10", "--T", "0.5", "--t-final", SHORT]
    status, out, err = run(capsys, "simulate", model, "sin(t)", *options)
    assert_one_line_error(status, out, err, "argument --initial q0", "has no start")
    csv = tmp_path / "r.csv"
    status, out, err = run(capsys, "simulate", model, "sin(t)", *options, "--initial", "q0=1",
                           "--initial", "w0=0", "--csv", str(csv))
    assert (status, err) == (0, "")
    q, w, u_q = sp.symbols("q w u_q", real=True)
    y, dy, ddy = (flatnr.symbols.flat_output_derivative(1, j) for j in range(3))
    line = flatnr.FlatModel("line", states=(q, w), inputs=(u_q,), dynamics=(w, u_q),
                            flat_output=(q,), parametrisation={q: y, w: dy, u_q: ddy})
    expected = flatnr.simulate(line, flatnr.Reference.from_expressions([sp.sin(flatnr.t)]),
                               10.0, 0.5, t_final=float(SHORT), q0=1.0, w0=0.0)
    lines = csv.read_text().splitlines()
    assert lines[0] == "t,q,w,u_q,r1,error"
    assert float(lines[-1].split(",")[-1]) == expected.error[-1]
    assert float(lines[-1].split(",")[-2]) == math.sin(float(SHORT))


def test_column_names_stay_unique():
    """A state named like a column of the CSV (error) keeps its name; the later column
    gets its role as prefix, so no column is lost."""
    import sympy as sp

    error, w, u = sp.symbols("error w u", real=True)
    y, dy, ddy = (flatnr.symbols.flat_output_derivative(1, j) for j in range(3))
    model = flatnr.FlatModel("clash", states=(error, w), inputs=(u,), dynamics=(w, u),
                             flat_output=(error,), parametrisation={error: y, w: dy, u: ddy})
    result = flatnr.simulate(model, flatnr.Reference.from_expressions([flatnr.t]), 10.0, 0.5,
                             t_final=0.01, error0=0.0, w0=1.0)
    table = cli.columns(result)
    assert list(table) == ["t", "error", "w", "u", "r1", "tracking_error"]
    np.testing.assert_array_equal(table["tracking_error"], result.error)
    np.testing.assert_array_equal(table["error"], result.state("error"))


def test_help_explains_model_and_reference(capsys):
    """simulate --help: the forms of MODEL (name, FILE.py:NAME, package.module:NAME) and of
    REFERENCE (name, expressions in t and the functions allowed), --initial, and that α
    and T are required for any other model."""
    status, out, _ = run(capsys, "simulate", "--help")
    words = " ".join(out.split())
    assert status == 0
    for text in ("FILE.py:NAME", "package.module:NAME", "comma-separated expressions in t",
                 "--initial NAME=VALUE", "required for any other model",
                 ", ".join(expressions.FUNCTIONS), '"20*cos(t/4), 20*sin(t/4)"'):
        assert text in words, text
