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
