"""The NR tracking controllers of a declared model, as sympy expressions of u̇_d (§III, §IV).

Each is u̇_d in z, r(t+T) (the symbols of :func:`flatnr.symbols.reference_ahead`),
``alpha`` and ``T``, with e = r(t+T) - g(z) and g the chain's predictor; "flat-ff" reads
the reference's derivatives r, ṙ, …, r^(k+2) at t instead
(:func:`flatnr.symbols.reference_derivatives`, :meth:`Controllers.reference_symbols`):

* "flat": ν̇ = α (∂g/∂ν)^{-1} e mapped through Φ (eq. closed-loop-controller);
* "direct": u̇_d = α (∂g/∂u_d)^{-1} e (eq. controller on the extended model);
* "direct+extra": "direct" plus ∂u_d/∂ỹ·ỹ̇ (§III-C), written that way, not through Φ:
  §III-C's claim is that it equals "flat";
* "modified": ν̇ = (∂g/∂ν)^{-1}(α e - ∂g/∂ỹ ỹ̇) mapped through Φ (§III-B);
* "flat-ff": "flat" with the reference's Taylor prediction for r(t+T) and the feedforward
  r^(k+2) (:attr:`Controllers.flat_ff`);
* "paper": the model's printed closed form (§IV), registered by :mod:`flatnr.paper`
  (:func:`register_printed`);

and any law a model is given by :meth:`flatnr.FlatModel.with_controller`.
"""

import sympy as sp

from ..errors import ParameterError
from ..symbols import T, alpha, reference_ahead, reference_derivatives
from .cache import derived

CONTROLLERS = ("flat", "direct", "direct+extra", "modified", "flat-ff", "paper")
"""Controller names; "paper" stays last (only the paper's models have a printed form)."""
DIRECT = ("direct", "direct+extra")
"""The controllers that need z = (x_d, u_d) (Assumptions 3 and 4 of §III-C)."""
FEEDFORWARD = ("flat-ff",)
"""The controllers that read the reference's derivatives r, ṙ, …, r^(k+2) at t, not r(t+T)."""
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
        z does not split into (x_d, u_d), :attr:`flatnr.system.chain.FlatChain.split`, and without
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
        return getattr(self, name.replace("+", "_").replace("-", "_"))

    def reference_order(self, name):
        """None when the controller ``name`` reads the reference ahead r(t+T); else the
        highest derivative q of the reference it reads at t (k + 2 for "flat-ff")."""
        self.check(name)
        return self.chain.k + 2 if name in FEEDFORWARD else None

    def reference_symbols(self, name):
        """The reference's symbols in the controller ``name``, in the order the numeric loop
        passes their values: r_1 … r_m (r(t+T), :func:`flatnr.symbols.reference_ahead`), or
        r_1^(0) … r_m^(0), r_1^(1) …, up to r_m^(q) (:meth:`reference_order` q,
        :func:`flatnr.symbols.reference_derivatives`)."""
        order = self.reference_order(name)
        if order is None:
            return reference_ahead(self.chain.m)
        return sp.Matrix(sum(reference_derivatives(self.chain.m, order), []))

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

    @derived
    def flat_ff(self):
        """"flat" with the reference's feedforward: ν̇ = r^(k+2) + α (∂g/∂ν)^{-1}
        (Σ_{i≤k+1} r^(i) T^i/i! - g(z)) mapped through Φ (§III-B, eq.
        closed-loop-controller), in z and the reference's derivatives r^(i) at t.

        The paper's law aims at r(t+T); this one at the reference's own Taylor prediction
        over T, with the same order k + 1 as the chain's predictor g, and adds the
        reference's top derivative to ν̇ = y^(k+2). On the chain the tracking error e = y - r
        then obeys the homogeneous NR loop e^(k+2) = -α (k+1)!/T^(k+1) Σ_{i≤k+1} e^(i)
        T^i/i!: its characteristic polynomial is P_α (§III-A), so the αT thresholds are
        unchanged, and a reference with k + 2 bounded derivatives is tracked exponentially,
        with no steady bias (the paper's law keeps one, of order r^(k+2) T^(k+1)/(k+1)! ·
        (T/(k+2) - 1/α)). It is flatness-based tracking control, the reference's flat
        feedforward plus a linear feedback on the flag error (Fliess, Lévine, Martin and
        Rouchon, Int. J. Control 61(6), 1995; Martin, Murray and Rouchon, "Flat systems",
        ECC 1997; Hagenmeyer and Delaleau, Int. J. Control 76(6), 2003), whose gains NR's
        (α, T) fix: the coefficients α (k+1)!/(i! T^(k+1-i)) of P_α.

        The modified law (§III-B) gets no feedforward: its homogeneous polynomial is
        c (s + α) Σ_{i≤k+1} (sT)^i/i!, c = (k+1)!/T^(k+1), not P_α, so the same
        construction would not give the loop whose thresholds the paper proves.

        Returns
        -------
        sympy.Matrix, shape (m, 1)
            u̇_d in z, the symbols :func:`flatnr.symbols.reference_derivatives` (m, k+2),
            ``alpha``, ``T`` and the parameters.
        """
        chain = self.chain
        derivatives = [sp.Matrix(row) for row in reference_derivatives(chain.m, chain.k + 2)]
        prediction = sum((T**i / sp.factorial(i) * derivatives[i] for i in range(chain.k + 2)),
                         sp.zeros(chain.m, 1))
        nu_dot = derivatives[-1] + alpha * self._inverse_gain * (prediction - chain.predictor)
        return chain.extra_terms + chain.du_dnu * nu_dot
