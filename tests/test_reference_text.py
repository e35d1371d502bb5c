"""A reference from text (Reference.from_text, flatnr.system.expressions): the expressions
sympy reads from the same text (the oracle), and nothing but arithmetic on t evaluated."""

import numpy as np
import pytest
import sympy as sp

import flatnr
from flatnr import Reference
from flatnr.system import expressions


def test_from_text_is_the_expressions_sympy_reads():
    """The circle: sympify's expressions in flatnr.t, values against numpy by hand, named
    by its text by default."""
    text = " 20*cos(t/4), 20*sin(t/4) "
    reference = Reference.from_text(text)
    expected = sp.Matrix(sp.sympify(text, locals={"t": flatnr.t}))
    assert (reference.expressions - expected).applyfunc(sp.simplify) == sp.zeros(2, 1)
    assert reference.name == text.strip() and reference.m == 2 and reference.start is None
    times = np.linspace(0.0, 10.0, 7)
    np.testing.assert_allclose(reference(times), [20 * np.cos(times / 4),
                                                  20 * np.sin(times / 4)], rtol=1e-14)
    np.testing.assert_allclose(reference.derivatives(times, 1)[1],
                               [-5 * np.sin(times / 4), 5 * np.cos(times / 4)], rtol=1e-14)


def test_from_text_takes_a_name_and_a_start_and_runs_as_the_sine():
    """The §V sine written out, with its start: the same run as the built-in sine."""
    reference = Reference.from_text("t/5, 10*sin(2*pi*t/50)", name="mine", start=(12, -4))
    assert (reference.name, reference.start) == ("mine", (12.0, -4.0))
    mine = flatnr.simulate("unicycle", reference, 100.0, 0.02, t_final=0.05)
    paper = flatnr.simulate("unicycle", "sine", 100.0, 0.02, t_final=0.05)
    np.testing.assert_array_equal(mine.error, paper.error)


@pytest.mark.parametrize("text, words", [
    ("__import__('os').system('touch X')", "not allowed"), ("x, t", "unknown name 'x'"),
    ("t^2", "**"), ("", "empty"), ("9**9**9", "too large"), ("1/0, t", "not finite"),
    ("t, (", "not an expression"), (None, "as a text"), ("sin, t", "is a function"),
    ("sqrt(-1)*t", "real expressions"), ("t" + "+t" * 6000, "too long"),
])
def test_from_text_errors_name_text(tmp_path, monkeypatch, text, words):
    """Anything but arithmetic on t, pi, E and the functions: ParameterError naming
    ``text``; no file appears (nothing was evaluated)."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(flatnr.ParameterError, match=words.replace("*", r"\*")) as caught:
        Reference.from_text(text)
    assert caught.value.parameter == "text" and "\n" not in str(caught.value)
    assert list(tmp_path.iterdir()) == []


def test_sympy_reads_only_checked_text(monkeypatch):
    """parse_expr is not called for a text the syntax check refuses."""
    calls = []
    real = expressions.parse_expr
    monkeypatch.setattr(expressions, "parse_expr", lambda *a, **k: calls.append(a) or real(*a, **k))
    for text in ("open('f'), t", "t.__class__", "(lambda: 1)(), t"):
        with pytest.raises(flatnr.ParameterError):
            Reference.from_text(text)
    assert calls == []
    Reference.from_text("t, 1")
    assert len(calls) == 1
