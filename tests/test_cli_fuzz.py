"""Fuzzing the command line (flatnr.cli) with hypothesis.

Argument lists for ``simulate`` are built from the options of the real parser: the
values are plausible numbers, extreme floats, negative numbers in every notation,
garbage strings, choices and non-choices, output paths good and bad (missing
directory, a directory, the same file twice, a special file, a name too long, an
unknown figure format); options repeat, lose their value, come before the
positional arguments. Every run, in process through ``main(argv)``, must keep the
contract of :mod:`flatnr.cli`:

* the exit status is 0 or 2, and no warning is issued (it would be printed on stderr);
* on 2: nothing on stdout, exactly one line on stderr, ``flatnr: error: …``, naming an
  argument, and the output directory exactly as before (no file, no temporary file);
* on 0: nothing on stderr, a summary on stdout without "nan" or "inf", and the output
  files given (the last of a repeated option) written, nothing else.

The same contract holds for the real-condition options (:func:`condition_lists`), for a
researcher's own model (``FILE.py:NAME`` in the example's
directory, good and bad, or ``package.module:NAME``), an expression reference and
``--initial NAME=VALUE`` (:func:`own_model_lists`); the parser of expression references
alone is fuzzed against sympy's own reading of the same text
(:func:`test_expression_references_read_as_sympy_does`).

The runs are kept cheap: short horizons, and an argument list whose run would take
between 10^5 and 10^11 steps (too long to run here, too small to fail at once for
lack of memory) or an accurate (DOP853) run of more than 100 steps is not run
(:func:`affordable`). Set FLATNR_FUZZ_EXAMPLES for a longer search.
"""

import argparse
import contextlib
import io
import json
import math
import os
import re
import tempfile
import warnings
from pathlib import Path

import sympy as sp
from flatnr.model import initial_keyword
from hypothesis import (
    HealthCheck,
    assume,
    currently_in_test_context,
    event,
    example,
    given,
    settings,
)
from hypothesis import strategies as st

import flatnr
from flatnr import cli
from flatnr.cli.initial import INITIAL
from flatnr.paper.scenarios import MODELS
from flatnr.system.expressions import FUNCTIONS
from flatnr.system.references import REFERENCES

EXAMPLES = int(os.environ.get("FLATNR_FUZZ_EXAMPLES", "300"))
"""Examples per fuzz test (the file runs in about 20 s with the default, always the same
examples; with FLATNR_FUZZ_EXAMPLES set, new random ones each run)."""
SIMULATE = next(action for action in cli._parser()._actions
                if isinstance(action, argparse._SubParsersAction)).choices["simulate"]
"""The real ``simulate`` parser, whose options the argument lists are built from."""
OPTIONS = {option: action for action in SIMULATE._actions for option in action.option_strings}
"""Every option string of ``simulate`` and its argparse action."""
ARGUMENT_NAMES = tuple(OPTIONS) + ("model", "reference", "COMMAND", "unrecognized arguments")
"""An error line names one of these (options, positional names, or the unknown ones)."""
PATH = "@"
"""Stands for the example's output directory in a path value."""

GARBAGE = st.text(st.characters(blacklist_characters="\x00", blacklist_categories=("Cs",)),
                  max_size=6).filter(lambda text: text not in ("bench", "figures"))
"""Any short string an argv can hold (no NUL, no lone surrogate)."""
NUMBER_TEXT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(-1e6, 1e6).map(lambda x: f"{x:e}"),
    st.floats(-1e6, 1e6).map(lambda x: f"{x:E}"),
    st.floats(-100, 100).map(lambda x: f"{x:.3f}".replace("0.", ".", 1)),
    st.integers(-10**6, 10**6).map(str),
    st.sampled_from(["-inf", "-Infinity", "nan", "-nan", "NaN", "1e309", "-1e309", "0", "-0",
                     "-0.0", "1_0", " 2", "0x1p3", "--1", "-", "1e", "e3", "-.5", "-1.2E+1",
                     "5e-324", "-5e-324", "1e-300", "1.7976931348623157e308"]),
    GARBAGE,
)
"""A number in any notation, extreme or not a number at all."""


def numbers(low, high):
    """Plausible numbers in [low, high] (or their negatives) most of the time, anything
    else otherwise."""
    plausible = st.floats(low, high).map(repr)
    return st.one_of(plausible, plausible, st.floats(-high, -low).map(repr), NUMBER_TEXT)


PATHS = st.sampled_from([
    "@/run.csv", "@/run.png", "@/run.pdf", "@/run", "@/run.txt", "@/run.pgf", "@/missing/r.csv",
    "@/sub", "@/sub/", "@", "", "@/fifo", "@/" + "x" * 300, "@/same", "@/sub/../same",
    "@/-dash.csv", "-dash.csv", "@/ü n i.csv", "@/run.csv/x", "run.csv", "sub/run.png", "-",
    "--csv", "nodir/",
])
"""Output paths, good and bad, in the example's directory (@, also the working directory
of the run, so that a relative path lands there)."""


MODEL_FILES = {
    "mass.py": """import sympy as sp
import flatnr
from flatnr.symbols import flat_output_derivatives
p_x, p_y, v_x, v_y, a_x, a_y = sp.symbols("p_x p_y v_x v_y a_x a_y", real=True)
(y_1, y_2), (dy_1, dy_2), (ddy_1, ddy_2) = flat_output_derivatives(2, 2)
model = flatnr.FlatModel(
    "point mass", states=(p_x, p_y, v_x, v_y), inputs=(a_x, a_y),
    dynamics=(v_x, v_y, a_x, a_y), flat_output=(p_x, p_y),
    parametrisation={p_x: y_1, p_y: y_2, v_x: dy_1, v_y: dy_2, a_x: ddy_1, a_y: ddy_2})
number = 1
""",
    "broken.py": "model = (\n",
    "raising.py": "import no_such_module_anywhere\n",
}
"""Model files written into every example's directory (before its snapshot)."""
MODEL_TEXTS = st.sampled_from([
    "@/mass.py:model", "@/mass.py:number", "@/mass.py:none", "@/missing.py:model",
    "@/broken.py:model", "@/raising.py:model", "@/mass.py", "json:loads", "no_module_x:model",
    "unicycle", "bicycle", ":", "@/sub:model", "@/fifo:model",
])
"""MODEL in every form, good and bad."""
REFERENCE_TEXTS = st.one_of(
    st.sampled_from(["20*cos(t/4), 20*sin(t/4)", "t/5, 10*sin(2*pi*t/50)", "t, 1", "t",
                     "sine", "spiral", "t, t, t", "__import__('os').system('touch @/X'), t",
                     "open('@/X', 'w'), t", "().__class__, t", "log(0), t", "sqrt(-1), t",
                     "t^2, t", "9**9**9, t", "exp(t)**1001, t", "t, x", ""]),
    GARBAGE)
"""REFERENCE: the paper's names, a few expressions (so that few kernels are generated),
malicious and garbage texts."""
INITIAL_ITEM = st.tuples(st.sampled_from(["px0", "py0", "vx0", "vy0", "theta0", "v0", "a0",
                                           "x0", ""]), numbers(-30.0, 30.0)).map("=".join)
INITIAL_ITEMS = st.one_of(INITIAL_ITEM, INITIAL_ITEM, INITIAL_ITEM, GARBAGE)
"""``--initial`` values: a keyword of some model (or none), then a number or anything."""


@st.composite
def own_model_lists(draw):
    """``simulate MODEL REFERENCE`` with any model, an expression reference often,
    --initial items and α, T or not, on a 10 ms run."""
    if draw(st.booleans()):
        argv = ["simulate", "@/mass.py:model", draw(st.sampled_from(
            ["20*cos(t/4), 20*sin(t/4)", "t/5, 10*sin(2*pi*t/50)", "t, 1"])), "--t-final",
            "0.01", "--alpha", repr(draw(st.floats(1.0, 50.0))), "--T",
            repr(draw(st.floats(0.05, 1.0)))]
        for key in ("px0", "py0", "vx0", "vy0"):
            argv += ["--initial", f"{key}={draw(st.floats(-30.0, 30.0))!r}"]
    else:
        argv = ["simulate", draw(MODEL_TEXTS), draw(REFERENCE_TEXTS), "--t-final", "0.01"]
        for option, low, high in (("--alpha", 1.0, 50.0), ("--T", 0.05, 1.0)):
            if draw(st.integers(0, 4)):
                argv += [option, draw(numbers(low, high))]
    for _ in range(draw(st.integers(0, 2))):
        argv += ["--initial", draw(INITIAL_ITEMS)]
    if draw(st.integers(0, 3)) == 0:
        argv += draw(option_items())
    return argv


def values(option):
    """The values of ``option`` (an option string of ``simulate``)."""
    action = OPTIONS[option]
    if option in ("--csv", "--plot"):
        return PATHS
    if action.choices:
        return st.one_of(st.sampled_from(list(action.choices)), GARBAGE)
    if option == "--initial":
        return INITIAL_ITEMS
    if option == "--every":
        return st.one_of(st.integers(-2, 3000).map(str), NUMBER_TEXT)
    if option in CONDITION_VALUES:
        return CONDITION_VALUES[option]
    return {"--alpha": numbers(1.0, 300.0), "--T": numbers(0.01, 1.5),
            "--dt": numbers(1e-4, 1e-2), "--t-final": numbers(1e-3, 0.5)}.get(
                option, numbers(-30.0, 30.0))


LIMIT_NAMES = st.sampled_from(["a", "omega_delta", "v", "delta", "omega", "px", "theta", "x",
                               ""])
BOUND = st.one_of(st.just(""), st.floats(-5.0, 5.0).map(repr), NUMBER_TEXT)
CONDITION_VALUES = {
    "--limit": st.one_of(st.tuples(LIMIT_NAMES, BOUND, BOUND)
                         .map(lambda parts: f"{parts[0]}={parts[1]}:{parts[2]}"), GARBAGE),
    "--noise": st.one_of(st.tuples(st.sampled_from(["px", "py", "theta", "v", "a", "q", ""]),
                                   st.one_of(st.floats(0.0, 0.1).map(repr), NUMBER_TEXT))
                         .map("=".join), GARBAGE),
    "--seed": st.one_of(st.integers(-3, 2**33).map(str), NUMBER_TEXT),
    "--delay": st.one_of(st.floats(0.0, 0.02).map(repr), NUMBER_TEXT),
    "--disc": st.one_of(st.sampled_from(["30,30,1", "12,-4,1", "-12,-13,1", "1,2", "0,0,0",
                                         "1e200,0,1", "nan,1,1", "1,2,3,4", "20,-10,0.5"]),
                        GARBAGE),
    "--half-plane": st.one_of(st.sampled_from(["0,1,10", "0,0,1", "0,1,-100", "1", "1,0,30",
                                               "inf,0,1"]), GARBAGE),
}
"""Values of the real-condition options: names of inputs and states of some model (or of
none), numbers in any notation, a few barriers (each a model of its own to derive, so few),
and garbage."""


@st.composite
def option_items(draw):
    """One option as tokens: with its value (sometimes as --option=value), without it (one
    in twenty), or an unknown option."""
    option = draw(st.sampled_from([*OPTIONS, "--unknown", "--T", "--t-final", "--csv"]))
    if option == "--unknown":
        return [draw(st.sampled_from(["--foo", "--t", "--px", "-x", "--alpha=", "--dt=1e-3", "--",
                                      "-", "---", "--=", "--json=1"]))]
    action = OPTIONS[option]
    if action.nargs == 0 or draw(st.integers(0, 19)) == 0:
        return [option]
    value = draw(values(option))
    return [f"{option}={value}"] if draw(st.integers(0, 9)) == 0 else [option, value]


@st.composite
def argument_lists(draw):
    """``simulate MODEL REFERENCE`` (either may be wrong or missing) among a few options,
    often a short horizon first (a later --t-final overrides it)."""
    items = [["--t-final", repr(draw(st.floats(1e-3, 0.5)))]] if draw(st.booleans()) else []
    items += [draw(option_items()) for _ in range(draw(st.integers(0, 5)))]
    at = draw(st.integers(0, len(items)))
    for choices in (MODELS, REFERENCES):
        kind = draw(st.integers(0, 29))
        if kind < 28:
            items.insert(at, [draw(st.sampled_from(list(choices)))])
            at += 1
        elif kind == 28:
            items.insert(at, [draw(GARBAGE)])
    command = draw(st.sampled_from(["simulate"] * 40 + ["", "simulat", "-h"]))
    return ([command] if command else []) + [token for item in items for token in item]


def affordable(argv):
    """Whether the run of ``argv`` is cheap enough to fuzz (see the module docstring)."""
    try:
        arguments = cli._parser().parse_args(argv)
    except (cli.CommandLineError, SystemExit):
        return True
    numbers = (arguments.dt, arguments.t_final)
    if not all(math.isfinite(x) and x > 0 for x in numbers):
        return True
    steps = arguments.t_final / arguments.dt
    if 1e5 < steps < 1e11:
        return False
    if arguments.plant is not None and steps > 2000:
        return False
    if arguments.method == "accurate":
        initial = [getattr(arguments, key) or 0.0 for key in INITIAL]
        return (steps <= 100 and (arguments.alpha or 0.0) <= 1e3
                and all(abs(x) <= 1e3 for x in initial if not math.isnan(x)))
    return True


def snapshot(directory):
    """Every entry under ``directory`` with its size and modification time."""
    return {str(path.relative_to(directory)): (path.lstat().st_size, path.lstat().st_mtime_ns)
            for path in Path(directory).rglob("*")}


def check_contract(argv):
    """Run ``main(argv)`` in a fresh output directory and assert the contract."""
    with tempfile.TemporaryDirectory() as directory:
        (Path(directory) / "sub").mkdir()
        os.mkfifo(Path(directory) / "fifo")
        for name, text in MODEL_FILES.items():
            (Path(directory) / name).write_text(text)
        argv = [token.replace(PATH, directory) for token in argv]
        before = snapshot(directory)
        out, err = io.StringIO(), io.StringIO()
        with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stdout(out), \
                contextlib.redirect_stderr(err), contextlib.chdir(directory):
            warnings.simplefilter("always")
            status = cli.main(argv)
        out, err = out.getvalue(), err.getvalue()
        if currently_in_test_context():
            event(f"status {status}: " + re.sub(r"['\"(].*", "", err)[15:60])
        assert status in (0, 2), (status, argv, err)
        assert [str(w.message) for w in caught] == [], argv
        if status == 2:
            assert out == "", argv
            assert err.startswith("flatnr: error: ") and err.endswith("\n"), (argv, err)
            assert len(err.splitlines()) == 1, (argv, err)
            assert any(name in err for name in ARGUMENT_NAMES), (argv, err)
            assert snapshot(directory) == before, (argv, err)
            return err
        assert err == "", (argv, err)
        assert out and not re.search("nan|inf", out, re.IGNORECASE), (argv, out)
        if argv[:1] == ["simulate"] and not {"-h", "--help"} & set(argv):
            arguments = cli._parser().parse_args(argv)
            written = {str(Path(os.path.realpath(Path(directory) / path))
                           .relative_to(os.path.realpath(directory)))
                       for path in (arguments.csv, arguments.plot) if path is not None}
            assert set(snapshot(directory)) == set(before) | written, argv
            for name in written:
                assert (Path(directory) / name).stat().st_size > 0, argv
        return out


FUZZ = settings(max_examples=EXAMPLES, deadline=None, database=None,
                derandomize="FLATNR_FUZZ_EXAMPLES" not in os.environ,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


@FUZZ
@given(argument_lists())
@example(["simulate", "unicycle", "sine", "--px0", "1e300", "--t-final", "0.01"])
@example(["simulate", "unicycle", "sine", "--px0", "1e200", "--t-final", "0.01", "--csv",
          "@/run.csv"])
@example(["simulate", "bicycle", "spiral", "--px0", "-1.2e1", "--t-final", "0.01"])
@example(["simulate", "unicycle", "sine", "--t-final", "0.01", "--dt", "5e-324"])
@example(["simulate", "unicycle", "sine", "--t-final", "0.01", "--dt", "1e-300"])
@example(["simulate", "unicycle", "sine", "--t-final", "0.01", "--csv", "@/run.csv", "--plot",
          "@/missing/run.png"])
@example(["simulate", "unicycle", "sine", "--t-final", "0.01", "--csv", "@/same", "--plot",
          "@/sub/../same"])
@example(["simulate", "unicycle", "sine", "--t-final", "0.01", "--csv", "@/fifo"])
@example(["simulate", "unicycle", "sine", "--t-final", "0.01", "--method", "accurate",
          "--v0", "-1e3"])
@example(["simulate", "car", "sine", "--every", "0", "--oops\nx"])
@example(["simulate", "unicycle", "sine", "--csv=-dash.csv", "--t-final", "0.01"])
def test_simulate_keeps_the_contract(argv):
    """Any argument list for ``simulate``: the contract of the module docstring."""
    assume(affordable(argv))
    check_contract(argv)


@FUZZ
@given(model=st.sampled_from(list(MODELS)), reference=st.sampled_from(list(REFERENCES)),
       option=st.sampled_from([f"--{key}" for key in INITIAL] + ["--alpha", "--T"]),
       value=st.floats(allow_nan=True, allow_infinity=True))
@example(model="unicycle", reference="sine", option="--px0", value=1e300)
@example(model="bicycle", reference="spiral", option="--T", value=1e300)
@example(model="bicycle", reference="sine", option="--theta0", value=-1e300)
def test_any_float_value(model, reference, option, value):
    """Any float (repr, so negative ones after a space) for an initial value, α or T on
    a 10 ms run: the contract, and a run that succeeds reports the value given."""
    argv = ["simulate", model, reference, option, repr(value), "--t-final", "0.01", "--json"]
    text = check_contract(argv)
    if not text.startswith("flatnr: error:"):
        document = json.loads(text)
        parameters = document["parameters"]
        given_value = (parameters["initial_state"][option[2:-1]] if option[2:-1]
                       in parameters["initial_state"] else parameters[option[2:]])
        assert given_value == value


@FUZZ
@given(own_model_lists())
@example(["simulate", "@/mass.py:model", "20*cos(t/4), 20*sin(t/4)", "--t-final", "0.01",
          "--alpha", "10", "--T", "0.5", "--initial", "px0=20", "--initial", "py0=0",
          "--initial", "vx0=0", "--initial", "vy0=5", "--csv", "@/run.csv", "--plot",
          "@/run.png"])
@example(["simulate", "@/mass.py:model", "__import__('os').system('touch @/X'), t",
          "--t-final", "0.01", "--alpha", "10", "--T", "0.5"])
@example(["simulate", "@/broken.py:model", "t, t", "--t-final", "0.01", "--csv", "@/run.csv"])
@example(["simulate", "unicycle", "t, 1", "--t-final", "0.01", "--initial", "px0=1",
          "--initial", "py0=1e308"])
def test_own_models_keep_the_contract(argv):
    """Any model (file, module, name; good or bad), reference (expressions, names,
    malicious or garbage text) and --initial items: the contract of the module docstring
    (which also sees that a malicious reference wrote no file)."""
    assume(affordable(argv))
    check_contract(argv)


@st.composite
def condition_lists(draw):
    """``simulate`` of a paper model on a 10 ms run with up to four real-condition options,
    good and bad, sometimes with --csv and --plot."""
    argv = ["simulate", draw(st.sampled_from(["bicycle", "unicycle"])),
            draw(st.sampled_from(["sine", "spiral"])), "--t-final", "0.01"]
    for _ in range(draw(st.integers(1, 4))):
        option = draw(st.sampled_from([*CONDITION_VALUES, "--windup", "--plant"]))
        value = draw(values(option))
        argv += [f"{option}={value}"] if draw(st.integers(0, 9)) == 0 else [option, value]
    if draw(st.integers(0, 3)) == 0:
        argv += ["--csv", "@/run.csv", "--plot", draw(st.sampled_from(["@/run.png",
                                                                       "@/missing/r.png"]))]
    return argv


@FUZZ
@given(condition_lists())
@example(["simulate", "bicycle", "sine", "--t-final", "0.01", "--limit", "a=-1:1", "--noise",
          "px=0.01", "--seed", "1", "--delay", "0.002", "--disc", "30,30,1", "--csv",
          "@/run.csv", "--plot", "@/run.png"])
@example(["simulate", "bicycle", "sine", "--t-final", "0.01", "--plant", "commonroad",
          "--limit", "omega_delta=-0.4:0.4"])
@example(["simulate", "bicycle", "sine", "--t-final", "0.01", "--delay", "1e308"])
@example(["simulate", "unicycle", "sine", "--t-final", "0.01", "--limit", "v=1e400:"])
@example(["simulate", "bicycle", "sine", "--t-final", "0.01", "--limit", "v=2:5"])
def test_condition_options_keep_the_contract(argv):
    """Any real-condition options (limits, windup, noise and seed, delay, barriers, the
    CommonRoad plant) with good and bad values: the contract of the module docstring."""
    check_contract(argv)


ATOMS = st.sampled_from(["t", "pi", "E", "2", "3", "0.5", "1e-3", "1_0", "x", "sin", "None",
                         "'t'", "()", "[t]", "t.real", "__import__", "open", "True"])
"""Leaves of an expression: the allowed names and numbers, and things to be refused."""
EXPRESSIONS = st.recursive(ATOMS, lambda inner: st.one_of(
    st.tuples(inner, st.sampled_from(["+", "-", "*", "/", "**", "^", "%", "<", " if t else "]),
              inner).map(lambda parts: f"({parts[0]}{parts[1]}{parts[2]})"),
    st.tuples(st.sampled_from([*FUNCTIONS, "open", "eval", "getattr", "Symbol"]),
              inner).map(lambda parts: f"{parts[0]}({parts[1]})"),
    inner.map(lambda expression: f"-{expression}")), max_leaves=8)
"""Expressions over ATOMS, mostly well formed, some with a part to be refused."""


def _same(parsed, expected):
    """Whether two sympy expressions are equal, structurally or at a few times."""
    if parsed == expected:
        return True
    difference = sp.lambdify(flatnr.t, parsed - expected, "mpmath")
    return all(abs(difference(value)) <= 1e-9 * (1 + abs(sp.lambdify(flatnr.t, expected,
                                                                     "mpmath")(value)))
               for value in (0.3, 1.7))


@FUZZ
@given(st.lists(EXPRESSIONS, min_size=1, max_size=3).map(", ".join))
@example("sin(t), (2**(3**2))")
@example("((t**3)**(1e-3))")
def test_expression_references_read_as_sympy_does(text):
    """parse_reference on any expression text: either a Reference whose expressions are
    those sympy's sympify reads from the same text (the oracle), in the real flatnr.t,
    or one CommandLineError line naming ``reference`` (never another exception)."""
    try:
        reference = cli.parse_reference(text)
    except cli.CommandLineError as error:
        assert str(error).startswith("argument reference: ") and "\n" not in str(error), text
        event("refused: " + re.sub(r"['\"(].*", "", str(error))[20:50])
        return
    expected = sp.sympify(text, locals={"t": flatnr.t})
    expected = list(expected) if isinstance(expected, tuple) else [expected]
    assert reference.expressions.free_symbols <= {flatnr.t}, text
    assert reference.m == len(expected), text
    for parsed, wanted in zip(reference.expressions, expected, strict=True):
        assert _same(parsed, wanted), (text, parsed, wanted)
    event("accepted")


def test_huge_but_finite_start():
    """--px0 1e200: every quantity of the run stays finite (|r - p| is computed without
    squaring), so the summary reports a finite error of that size, never "inf"."""
    text = check_contract(["simulate", "unicycle", "sine", "--px0", "1e200", "--t-final",
                           "0.01", "--json"])
    error = json.loads(text)["final_error"]
    assert math.isfinite(error) and 1e199 < error < 1e201


def test_models_cover_the_fuzzed_options():
    """The fuzzer's options are those of the parser: every initial value of every model
    and the run's numbers (so a new option is fuzzed without editing this file)."""
    for model in flatnr.paper.MODELS.values():
        for component in model.chain.z:
            assert f"--{initial_keyword(component)}" in OPTIONS
    assert {"--alpha", "--T", "--dt", "--t-final", "--csv", "--plot", "--every"} <= set(OPTIONS)
    assert {"--limit", "--windup", "--noise", "--seed", "--delay", "--disc", "--half-plane",
            "--plant"} <= set(OPTIONS)
