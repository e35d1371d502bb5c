"""How flatnr names the states and inputs of a model: one rule, everywhere.

A component of the closed-loop state z (a state, or an input that the dynamic extension of
§III-C integrates) is named by its sympy Symbol, or by a string: the symbol's name, with or
without its underscores. ``"p_x"`` and ``"px"`` name p_x, ``"omega_delta"`` and
``"omegadelta"`` name ω_δ, ``"theta_1"`` and ``"theta1"`` name θ_1. The rule holds for the
keys of ``limits=`` and ``noise=`` (:func:`flatnr.simulate`), ``initial=`` of
:func:`flatnr.monte_carlo`, and the command line's ``NAME=VALUE`` options.

An initial value is a keyword: the name followed by 0, ``px0`` or ``p_x0``, ``theta10`` or
``theta_10``. Results name a component by its name without underscores (``"px"``:
:attr:`flatnr.Simulation.z_names`, the columns of a CSV file), so that a name a result gives
is one the rule accepts.
"""

import sympy as sp

from ..errors import ParameterError


def plain(symbol):
    """The name of ``symbol`` without underscores (``p_x`` → ``"px"``)."""
    return symbol.name.replace("_", "")


def initial_keyword(symbol):
    """The initial-value keyword of a component of z: :func:`plain`, then 0."""
    return plain(symbol) + "0"


def find(key, components, parameter, what):
    """The symbol of ``components`` that ``key`` (a sympy Symbol or a string) names.

    Raises
    ------
    ParameterError
        Naming ``parameter``, when ``key`` names none of them (``what`` says what they
        are, e.g. "an input or a state of the bicycle") or more than one.
    """
    if isinstance(key, sp.Symbol):
        found = [c for c in components if c == key]
    elif isinstance(key, str):
        found = [c for c in components if key in (c.name, plain(c))]
        if not found:
            found = [c for c in components if key.replace("_", "") == plain(c)]
    else:
        found = []
    if len(found) != 1:
        choices = ", ".join(c.name for c in components)
        problem = "names more than one" if found else "is not"
        raise ParameterError(parameter, f"{key!r} {problem} {what}; use one of {choices} "
                                        f"(with or without the underscores, or the symbol)")
    return found[0]


def canonical_initial(components, initial):
    """``initial`` (keyword → value) with every keyword that names a component of
    ``components`` written as :func:`initial_keyword`; other keywords are kept as given.

    Raises
    ------
    ParameterError
        When two keywords name the same component (``px0`` and ``p_x0``).
    """
    by_plain = {initial_keyword(c): c for c in components}
    canonical = {}
    for keyword, value in initial.items():
        name = keyword.replace("_", "") if isinstance(keyword, str) else keyword
        name = name if name in by_plain else keyword
        if name in canonical:
            raise ParameterError(keyword, f"gives the initial value of "
                                          f"{by_plain[name].name} a second time; give it once")
        canonical[name] = value
    return canonical
