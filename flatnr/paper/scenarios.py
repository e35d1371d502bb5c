"""The paper's scenarios (§IV, §V): its two models, gains, starts and printed formulas.

A :class:`flatnr.FlatModel` needs none of this. Importing this module registers the two
models with :mod:`flatnr.system.catalogue`, so that they are found by name
(:func:`flatnr.get_model`) and their paper settings by declaration (:func:`setting`): a
user's model called "bicycle" with other dynamics has no paper setting, and their printed
closed forms become the controller "paper". The references of §V, with their paper starts,
are :func:`flatnr.sine` and :func:`flatnr.spiral`.
"""

import sympy as sp

from ..models import bicycle, unicycle
from ..system import catalogue
from ..system.catalogue import Setting, get_model

DT = 1e-3
"""The paper's forward-Euler step [s] (§V)."""
T_FINAL = 100.0
"""The paper's horizon [s] (§V)."""


MODELS = {"unicycle": unicycle.model, "bicycle": bicycle.model}
"""The paper's models by name."""
SETTINGS = {
    "unicycle": Setting(alpha=100.0, T=0.02, initial={unicycle.theta: sp.pi / 2, unicycle.v: 1.0},
                        controls=unicycle.paper_controls),
    "bicycle": Setting(alpha=30.0, T=0.8,
                       initial={bicycle.theta: sp.pi / 2, bicycle.v: 1.0, bicycle.delta: 0.0,
                                bicycle.a: 0.0},
                       controls=bicycle.paper_controls),
}
"""The paper's settings by model name."""
for _name, _model in MODELS.items():
    catalogue.register(_name, _model, SETTINGS[_name])


def setting(model):
    """The paper's :class:`~flatnr.system.catalogue.Setting` of ``model`` (a name or a
    FlatModel), or None when the paper has none for it (any parameter values: the declaration
    decides)."""
    return catalogue.setting(model)


def printed_controls(model):
    """The printed closed form of u̇_d (§IV) of ``model``, read literally.

    Raises
    ------
    ParameterError
        When the paper prints none for ``model``, naming ``controller``.
    """
    return get_model(model).controllers["paper"]
