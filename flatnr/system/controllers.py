"""The NR tracking controllers of a declared model, as sympy expressions of u̇_d (§III, §IV).

Each is u̇_d in z, r(t+T) (the symbols of :func:`flatnr.symbols.reference_ahead`),
``alpha`` and ``T``, with e = r(t+T) - g(z) and g the chain's predictor:

* "flat": ν̇ = α (∂g/∂ν)^{-1} e mapped through Φ (eq. closed-loop-controller);
* "direct": u̇_d = α (∂g/∂u_d)^{-1} e (eq. controller on the extended model);
* "direct+extra": "direct" plus ∂u_d/∂ỹ·ỹ̇ (§III-C), written that way, not through Φ:
  §III-C's claim is that it equals "flat";
* "modified": ν̇ = (∂g/∂ν)^{-1}(α e - ∂g/∂ỹ ỹ̇) mapped through Φ (§III-B);
* "paper": the model's printed closed form (§IV), registered by :mod:`flatnr.paper`
  (:func:`register_printed`);

and any law a model is given by :meth:`flatnr.FlatModel.with_controller`.
"""

import sympy as sp

from ..errors import ParameterError
from ..symbols import T, alpha, reference_ahead
from .cache import derived

CONTROLLERS = ("flat", "direct", "direct+extra", "modified", "paper")
"""Controller names; "paper" stays last (only the paper's models have a printed form)."""
DIRECT = ("direct", "direct+extra")
"""The controllers that need z = (x_d, u_d) (Assumptions 3 and 4 of §III-C)."""
PRINTED = {}
"""Declaration key → a function returning a printed closed form of u̇_d (the "paper" law)."""


def register_printed(model, controls):
    """Make ``controls`` (a function returning a sympy Matrix of u̇_d) the controller "paper"
    of ``model``'s declaration."""
    PRINTED[model.declaration_key] = controls


class Controllers:
    """The controllers of ``model`` (a :class:`flatnr.FlatModel`), derived on first use."""

    def __init__(self, model):
        self.model = model
        self.chain = model.chain
        self.declaration_key = model.declaration_key

    def __repr__(self):
        return f"<Controllers of the {self.model.name}>"

    @property
    def names(self):
        """The controller names of this model: :data:`CONTROLLERS` (without the direct NR when
        z does not split into (x_d, u_d), :attr:`flatnr.chain.FlatChain.split`, and without
        "paper" when no printed form is registered for it), then its own laws."""
        skipped = (() if self.chain.split else DIRECT) + (
            () if self.declaration_key in PRINTED else ("paper",))
        return tuple(c for c in CONTROLLERS if c not in skipped) + tuple(
            self.model.own_controllers)

    def check(self, name):
        """``name`` if it is a controller of this model, else ParameterError naming
        ``controller``."""
        if name in DIRECT and not self.chain.split:
            raise ParameterError("controller", self.chain.split_failure())
        if name == "paper" and self.declaration_key not in PRINTED:
            others = [name for name in self.names if name != "paper"]
            raise ParameterError("controller", f"the paper prints no closed form for the "
                                               f"{self.model.name}; use {', '.join(others)}")
        if not isinstance(name, str) or name not in self.names:
            raise ParameterError("controller", f"unknown controller {name!r}; use one of "
                                               f"{', '.join(self.names)}")
        return name

    def __getitem__(self, name):
        """u̇_d of the controller ``name`` (a sympy Matrix)."""
        self.check(name)
        if name in self.model.own_controllers:
            return self.model.own_controllers[name]
        if name == "paper":
            return PRINTED[self.declaration_key]()
        return getattr(self, name.replace("+", "_"))

    @property
    def _error(self):
        return reference_ahead(self.chain.m) - self.chain.predictor

    @property
    def _inverse_gain(self):
        return sp.factorial(self.chain.k + 1) / T ** (self.chain.k + 1)

    @derived
    def flat(self):
        """ν̇ = α (∂g/∂ν)^{-1} e mapped through Φ (eq. closed-loop-controller)."""
        chain = self.chain
        return chain.extra_terms + chain.du_dnu * alpha * self._inverse_gain * self._error

    @derived
    def direct(self):
        """u̇_d = α (∂g/∂u_d)^{-1} e (eq. controller on the extended model)."""
        return sp.simplify(alpha * self.chain.dg_du.inv() * self._error)

    @property
    def direct_extra(self):
        """"direct" plus ∂u_d/∂ỹ·ỹ̇ (§III-C)."""
        return self.direct + self.chain.extra_terms

    @derived
    def modified(self):
        """ν̇ = (∂g/∂ν)^{-1}(α e - ∂g/∂ỹ ỹ̇) mapped through Φ (§III-B)."""
        chain = self.chain
        drift = sum((T**i / sp.factorial(i) * chain.flag[i + 1] for i in range(chain.k + 1)),
                    sp.zeros(chain.m, 1))
        return chain.extra_terms + chain.du_dnu * self._inverse_gain * (alpha * self._error
                                                                          - drift)
