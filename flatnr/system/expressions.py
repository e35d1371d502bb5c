"""Reading a reference r(t) from text: ``"20*cos(t/4), 20*sin(t/4)"`` as sympy expressions.

The text is read by sympy's ``parse_expr`` only after a whitelist of Python's own syntax
tree has passed it (:func:`parse_expressions`): numbers, ``t``, ``pi``, ``E``, arithmetic
and calls of :data:`FUNCTIONS`, nothing else, as ``parse_expr`` alone evaluates any Python.
The whitelist is written here by hand: sympy's parser has none. ``parse_expr`` then runs
with a namespace of just these names and no builtins.
"""

import ast
import math

import sympy as sp
from sympy.parsing.sympy_parser import auto_number, parse_expr

from ..errors import ParameterError
from ..symbols import t

FUNCTIONS = {name: getattr(sp, name) for name in (
    "sin", "cos", "tan", "cot", "sec", "csc", "asin", "acos", "atan", "atan2", "sinh", "cosh",
    "tanh", "asinh", "acosh", "atanh", "exp", "log", "sqrt", "Abs")}
"""The functions an expression may call (sympy's, by their sympy names)."""
CONSTANTS = {"pi": sp.pi, "E": sp.E}
"""The named constants an expression may use, besides numbers and ``t``."""
_FLOATS = {name: getattr(math, name, None) for name in FUNCTIONS} | {
    "cot": lambda x: 1 / math.tan(x), "sec": lambda x: 1 / math.cos(x),
    "csc": lambda x: 1 / math.sin(x), "Abs": abs, "pi": math.pi, "E": math.e}
"""The float counterparts of FUNCTIONS and CONSTANTS, for the size check of constants."""
MAX_POWER = 1000
"""The largest magnitude of a constant exponent (sympy would otherwise expand an exact
power such as ``(2*t)**(10**9)`` digit by digit)."""
MAX_CONSTANT = 1e300
"""The largest magnitude of a constant part of an expression."""
MAX_LENGTH = 10_000
"""The longest text, in characters."""
EXAMPLE = "\"20*cos(t/4), 20*sin(t/4)\""
"""An example of the text, for the messages."""


def _constant(node, parameter):
    """The float value of the syntax tree ``node`` when it has no ``t``, else None (also
    when floats cannot tell: a domain error); ParameterError for a number too large."""
    try:
        if isinstance(node, ast.Constant):
            value = float(node.value)
        elif isinstance(node, ast.Name):
            return _FLOATS[node.id] if node.id in CONSTANTS else None
        elif isinstance(node, ast.UnaryOp):
            value = _constant(node.operand, parameter)
            return None if value is None else -value if isinstance(node.op, ast.USub) else value
        elif isinstance(node, ast.BinOp):
            left, right = _constant(node.left, parameter), _constant(node.right, parameter)
            if isinstance(node.op, ast.Pow) and right is not None and abs(right) > MAX_POWER:
                raise ParameterError(parameter, f"the exponent {ast.unparse(node.right)} is too "
                                                f"large (at most {MAX_POWER} in magnitude)")
            if left is None or right is None:
                return None
            operation = {ast.Add: float.__add__, ast.Sub: float.__sub__,
                         ast.Mult: float.__mul__, ast.Div: float.__truediv__,
                         ast.Pow: math.pow}[type(node.op)]
            value = operation(left, right)
        else:
            arguments = [_constant(argument, parameter) for argument in node.args]
            if any(argument is None for argument in arguments):
                return None
            value = _FLOATS[node.func.id](*arguments)
    except OverflowError:
        value = math.inf
    except (ValueError, ZeroDivisionError, TypeError) as error:
        if isinstance(error, ParameterError):
            raise
        return None
    if not abs(value) <= MAX_CONSTANT:
        raise ParameterError(parameter, f"the number {ast.unparse(node)} is too large (at most "
                                        f"{MAX_CONSTANT:g} in magnitude)")
    return value


def _check_syntax(node, parameter):
    """Refuse any syntax but numbers, t, pi, E, + - * / ** and calls of FUNCTIONS."""
    allowed = f"the functions {', '.join(FUNCTIONS)}"
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, int | float):
            raise ParameterError(parameter, f"{ast.unparse(node)} is not a real number; use "
                                            f"numbers, t, pi, E and {allowed}")
    elif isinstance(node, ast.Name):
        if node.id in FUNCTIONS:
            raise ParameterError(parameter, f"{node.id} is a function; call it, {node.id}(...)")
        if node.id != "t" and node.id not in CONSTANTS:
            raise ParameterError(parameter, f"unknown name {node.id!r}; the expressions may use "
                                            f"only t, pi, E and {allowed}")
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.UAdd | ast.USub):
        _check_syntax(node.operand, parameter)
    elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.BitXor):
        raise ParameterError(parameter, "^ is not a power here; write ** (t**2)")
    elif isinstance(node, ast.BinOp) and isinstance(
            node.op, ast.Add | ast.Sub | ast.Mult | ast.Div | ast.Pow):
        _check_syntax(node.left, parameter)
        _check_syntax(node.right, parameter)
    elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
          and node.func.id in FUNCTIONS and not node.keywords
          and not any(isinstance(argument, ast.Starred) for argument in node.args)):
        for argument in node.args:
            _check_syntax(argument, parameter)
    else:
        raise ParameterError(parameter, f"{ast.unparse(node)[:40]!r} is not allowed; use "
                                        f"numbers, t, pi, E, + - * / ** and {allowed}")


def parse_expressions(text, parameter="text"):
    """The comma-separated expressions in ``t`` of ``text``, as sympy expressions in
    :data:`flatnr.t`.

    The text is Python syntax restricted to numbers, ``t``, ``pi``, ``E``, ``+ - * /
    **`` and calls of :data:`FUNCTIONS` (checked on its syntax tree), with constants of
    at most :data:`MAX_CONSTANT` and constant exponents of at most :data:`MAX_POWER` in
    magnitude, at most :data:`MAX_LENGTH` characters; only then is it read by
    ``parse_expr`` with a namespace of just these names and no builtins.

    Parameters
    ----------
    text : str
        E.g. ``"20*cos(t/4), 20*sin(t/4)"``, one expression per component of r(t).
    parameter : str
        The name the errors give the text.

    Returns
    -------
    list of sympy.Expr
        One per component, each finite (no ``zoo``, ``oo`` or ``nan``).

    Raises
    ------
    ParameterError
        Naming ``parameter``, for anything else.
    """
    if not isinstance(text, str):
        raise ParameterError(parameter, f"give the expressions as a text, e.g. {EXAMPLE}, "
                                        f"got {text!r}")
    if not text.strip():
        raise ParameterError(parameter, f"give comma-separated expressions in t, e.g. "
                                        f"{EXAMPLE}, not an empty text")
    if len(text) > MAX_LENGTH:
        raise ParameterError(parameter, f"{len(text)} characters is too long (at most "
                                        f"{MAX_LENGTH})")
    try:
        tree = ast.parse(text.strip(), mode="eval").body
        parts = tree.elts if isinstance(tree, ast.Tuple) else [tree]
        for part in parts:
            _check_syntax(part, parameter)
            _constant(part, parameter)
        expressions = parse_expr(text.strip(), local_dict={"t": t},
                                 global_dict={"__builtins__": {}, "Integer": sp.Integer,
                                              "Float": sp.Float} | FUNCTIONS | CONSTANTS,
                                 transformations=(auto_number,))
    except SyntaxError as error:
        raise ParameterError(parameter, f"{text!r} is not an expression ({error.msg}); give "
                                        f"comma-separated expressions in t, e.g. "
                                        f"{EXAMPLE}") from None
    except (RecursionError, MemoryError):
        raise ParameterError(parameter, "the expressions are nested too deeply; simplify "
                                        "them") from None
    except (TypeError, ValueError, ArithmeticError) as error:
        if isinstance(error, ParameterError):
            raise
        raise ParameterError(parameter, f"{text!r} cannot be read ({type(error).__name__}: "
                                        f"{error}); check the functions' arguments") from None
    expressions = list(expressions) if isinstance(expressions, tuple) else [expressions]
    for expression in expressions:
        if expression.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
            raise ParameterError(parameter, f"{expression} is not finite; check the "
                                            f"expressions")
    return expressions
