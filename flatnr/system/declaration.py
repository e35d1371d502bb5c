"""The check of a declaration's symbols, shared by :class:`flatnr.system.model.FlatModel`
and :mod:`flatnr.system.derivation`."""

import sympy as sp

from ..errors import ParameterError


def symbol_sequence(name, values):
    """``values`` as a tuple of sympy Symbols (a dict gives its keys).

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    values : iterable of sympy.Symbol

    Raises
    ------
    ParameterError
        Naming ``name``, when ``values`` is not iterable or holds something else.
    """
    try:
        declared = tuple(values)
    except TypeError:
        raise ParameterError(name, f"give a sequence of sympy Symbols, got {values!r}") from None
    for symbol in declared:
        if not isinstance(symbol, sp.Symbol):
            raise ParameterError(name, f"{symbol!r} is not a sympy Symbol; declare it with "
                                       f"sympy.Symbol(...)")
    return declared


def check_order_count(name, n, input_orders, at_least=()):
    """Refuse inputs whose orders cannot fit §III-C's construction: ``Σ_j o_j ≠ n``.

    Parameters
    ----------
    name : str or None
        The model's name, for the message.
    n : int
        The number of states.
    input_orders : dict
        ``{input: o_j}``, the highest derivative of y that Φ of each input uses (a lower
        bound for the inputs in ``at_least``).
    at_least : collection, optional
        Inputs whose order is only known to be at least the one given.

    Raises
    ------
    ParameterError
        Naming ``inputs`` when the orders do not sum to n: z = (x, u, u̇, …) and
        w = (ỹ, ν) cannot have the same dimension whatever k (Assumption 4).
    """
    total = sum(input_orders.values())
    if total == n and not at_least:
        return
    listed = ", ".join(f"{u.name}: {'≥ ' * (u in at_least)}{o}" for u, o in input_orders.items())
    count = abs(n - total)
    if at_least:
        sums, difference = f"sum to at least {total}", "fewer components"
    else:
        sums = f"sum to {total}"
        difference = f"{count} component{'s' * (count > 1)} {'fewer' if total > n else 'more'}"
    raise ParameterError(
        "inputs",
        f"no dynamic extension of the inputs fits §III-C's construction"
        f"{f' for the {name}' if name else ''}: Φ of the inputs uses y up to the orders "
        f"{listed}, which {sums}, but there are n = {n} states; z = (x, u, u̇, …) then has "
        f"{difference} than w = (ỹ, ν) whatever k, and Assumption 4 (z and w of the same "
        f"dimension, ∂Φ/∂w invertible) cannot hold. Declare inputs whose orders sum to n (a "
        f"static change of inputs, e.g. one that Φ gives from lower derivatives)")
