"""The two safety scenarios of the senior author's MATLAB code, with the HOCBF filter of
:mod:`flatnr.conditions.barriers` on the rear-axle kinematic bicycle
(:mod:`flatnr.models.kinematic_bicycle`).

Both run the "flat" NR law (k = 1: ν = ÿ, ν̇ = y^(3)) with α = 5 and forward Euler,
dt = 0.01 s, from a start that satisfies ψ_0, ψ_1, ψ_2 >= 0:

* :func:`lane_change`: T = 0.6 s, keep p_x >= -σ, σ = 2 m (``HalfPlane((1, 0), σ)``),
  start (σ, 0) heading π/2 at 10 m/s; the reference runs straight up at 5 m/s for 6 s,
  then a cubic lane change over 1 s to x = -σ (the boundary itself), then straight on;
* :func:`obstacle`: T = 1 s, stay outside the disc of centre (2, 2) and radius 2 m
  (``Disc((2, 2), 2)``), start (-8, -8) heading 0 at 2 m/s; the reference moves at 1 m/s
  in a straight line from a tenth of the way to (8, 6), and passes through the disc.

Time convention: the MATLAB loops aim at r_M(t) over the horizon T, while flatnr's law
aims at r(t+T) (eq. controller); the scenarios' references are r(t) = r_M(t - T), which
gives the same law.

Comparison with the MATLAB closed forms (``kinematic_bicycle_lanechange.m``,
``build_parametric_functions.m``), term by term, with ν̇_nom = α φ, φ = 2/T² (r - y) -
2/T ẏ - ÿ (the "flat" law, equal to α (∂g/∂ν)^{-1} e), and the last condition
ψ_3 = h⃛ + (γ1+γ2+γ3) ḧ + (γ1γ2+γ1γ3+γ2γ3) ḣ + γ1γ2γ3 h:

* half-plane, h = p_x + σ: the MATLAB ζ = α φ_1 + (Γ+Γ'+Γ'') ÿ_1 + (ΓΓ'+ΓΓ''+Γ'Γ'') ẏ_1
  + ΓΓ'Γ'' (y_1 + σ) and correction (max(0, -ζ), 0) equal ψ_3 and the projection
  (a = (1, 0), ‖a‖² = 1) term by term;
* disc, h = ‖y - o‖² - D², ḣ = 2 (y-o)·ẏ, ḧ = 2 (y-o)·ÿ + 2‖ẏ‖², h⃛ = 2 (y-o)·ν̇ + 6 ẏ·ÿ:
  the MATLAB 2ζ has the terms 2 (y-o)·α φ + 6 ẏ·ÿ (h⃛, equal), (Γ'+Γ'') ḧ where ψ_3 has
  (γ1+γ2+γ3) ḧ, (ΓΓ'+Γ'Γ'') ḣ where ψ_3 has (γ1γ2+γ1γ3+γ2γ3) ḣ, and ΓΓ'Γ'' h (equal):
  it lacks γ1 ḧ and γ1γ3 ḣ, the terms of d/dt(γ1 ψ_0 …) that a second derivative of
  h_p = ḣ + Γ h would contribute; it is the HOCBF of the gains only when γ1 = 0. The
  correction -ζ (y-o)/‖y-o‖² is the projection, since a = 2 (y-o) gives
  -(a·ν̇+b) a/‖a‖² = -(ψ_3/2) (y-o)/‖y-o‖². This module uses the derived ψ_3.

Other differences: the MATLAB integrates the chain and the bicycle side by side and reads
y, ẏ back from the bicycle; here z is integrated and Ψ(z) is exact. The obstacle
reference is advanced one step before it is used (r_M(t) = r0 + (t + dt) d), kept here.
The gains are the ones the MATLAB's start-dependent rules give at these starts: lane change
(10, 3, 100) 1/s; obstacle (100/49, 80/39, 1/2) 1/s (γ1 = 10 (-ḣ/h), γ2 = 10 (-(ḧ+ḣ)/(ḣ+h))
at the start, the latter with the first call's Γ = 1, as the MATLAB closures capture it).
"""

from dataclasses import dataclass
from functools import cache, cached_property

import sympy as sp

from ..conditions import barriers as barrier_filter
from ..errors import ParameterError
from ..models import kinematic_bicycle
from ..simulation.run import simulate
from ..symbols import t
from ..system.references import Reference

DT = 0.01
"""The Euler step of both scenarios [s]."""
ALPHA = 5.0
"""The speedup α of both scenarios."""


@dataclass(frozen=True)
class Scenario:
    """A safety scenario: the model, reference, start, gains and barriers of one run.

    Attributes
    ----------
    name : str
    model : flatnr.FlatModel
        The nominal model (no filter).
    reference : flatnr.Reference
        r(t), with r(t+T) the MATLAB's r_M(t).
    initial : dict
        The initial values by keyword of :func:`flatnr.simulate` (``px0`` …).
    alpha : float
        The speedup α.
    T : float
        The prediction horizon [s].
    dt : float
        The Euler step [s].
    t_final : float
        The duration [s].
    barriers : tuple of flatnr.barriers.Barrier
    """

    name: str
    model: object
    reference: Reference
    initial: dict
    alpha: float
    T: float
    dt: float
    t_final: float
    barriers: tuple

    @cached_property
    def filtered_model(self):
        """The model with the "flat+barrier" law
        (:func:`flatnr.conditions.barriers.filtered_model`)."""
        return barrier_filter.filtered_model(self.model, self.barriers, "flat")


def _cubic(start, start_rate, end, end_rate):
    """The cubic c(s) on s ∈ [0, 1] with the given values and slopes at 0 and 1."""
    s = sp.Symbol("s")
    c = sp.symbols("c0:4")
    cubic = sum(ci * s**i for i, ci in enumerate(c))
    solution = sp.solve([cubic.subs(s, 0) - start, cubic.diff(s).subs(s, 0) - start_rate,
                         cubic.subs(s, 1) - end, cubic.diff(s).subs(s, 1) - end_rate], c)
    return sp.Lambda(s, cubic.subs(solution))


@cache
def lane_change():
    """The lane change: keep p_x >= -σ (σ = 2 m), T = 0.6 s, 13 s (the MATLAB's run).

    r_M(t) = (σ, 5 + 5t) for t < 6 s; the cubic from (σ, 35) with velocity (0, 10) to
    (-σ, 39) with velocity (0, 10) over 6 ≤ t < 7 s; then (-σ, 39 + 10 (t - 7)).
    """
    sigma, speed, heading = 2, 10, sp.pi / 2
    straight_time, straight_speed, offset, shift = 6, 5, 5, 4
    along = _cubic(sigma, speed * sp.cos(heading), -sigma, speed * sp.cos(heading))
    up = _cubic(0, speed * sp.sin(heading), shift, speed * sp.sin(heading))
    T = sp.Rational(3, 5)
    s = t - T - straight_time
    top = offset + straight_speed * straight_time
    reference = Reference.from_expressions([
        sp.Piecewise((sigma, s < 0), (along(s), s < 1), (-sigma, True)),
        sp.Piecewise((offset + straight_speed * (t - T), s < 0), (top + up(s), s < 1),
                     (top + shift + speed * sp.sin(heading) * (s - 1), True)),
    ], name="lane change")
    return Scenario(name="lane change", model=kinematic_bicycle.model, reference=reference,
                    initial=dict(px0=float(sigma), py0=0.0, theta0=float(heading),
                                 v0=float(speed), delta0=0.0, a0=0.0),
                    alpha=ALPHA, T=float(T), dt=DT, t_final=13.0,
                    barriers=(barrier_filter.HalfPlane((1, 0), sigma, gains=(10, 3, 100)),))


@cache
def obstacle():
    """The obstacle: stay outside the disc of centre (2, 2), radius 2 m, T = 1 s.

    r_M(t) = r0 + (t + dt) d until it reaches (8, 6), with r0 = p0 + ((8, 6) - p0)/10,
    p0 = (-8, -8), d the unit vector from r0 to (8, 6); the run lasts ‖(8, 6) - r0‖
    (rounded down to dt), as the MATLAB's.
    """
    start, goal = sp.Matrix([-8, -8]), sp.Matrix([8, 6])
    r0 = start + (goal - start) / 10
    distance = (goal - r0).norm()
    direction = (goal - r0) / distance
    T, dt = 1, sp.Rational(1, 100)
    travelled = t - T + dt
    reference = Reference.from_expressions(
        [sp.Piecewise((r0[i] + travelled * direction[i], travelled < distance), (goal[i], True))
         for i in range(2)], name="obstacle")
    steps = int(sp.floor(distance / dt))
    gains = (sp.Rational(100, 49), sp.Rational(80, 39), sp.Rational(1, 2))
    return Scenario(name="obstacle", model=kinematic_bicycle.model, reference=reference,
                    initial=dict(px0=-8.0, py0=-8.0, theta0=0.0, v0=2.0, delta0=0.0, a0=0.0),
                    alpha=ALPHA, T=float(T), dt=float(dt), t_final=steps * float(dt),
                    barriers=(barrier_filter.Disc((2, 2), 2, gains=tuple(map(float, gains))),))


SCENARIOS = {"lane change": lane_change, "obstacle": obstacle}
"""The scenarios by name."""


def get_scenario(scenario):
    """``scenario`` itself if it is a :class:`Scenario`, else the one of that name.

    Raises
    ------
    ParameterError
        For anything else.
    """
    if isinstance(scenario, Scenario):
        return scenario
    if not isinstance(scenario, str) or scenario not in SCENARIOS:
        raise ParameterError("scenario", f"unknown scenario {scenario!r}; use one of "
                                         f"{sorted(SCENARIOS)} or a flatnr.safety.Scenario")
    return SCENARIOS[scenario]()


def run(scenario, filtered=True):
    """Simulate ``scenario`` with the safety filter (``filtered=True``) or the nominal
    "flat" law alone.

    Parameters
    ----------
    scenario : Scenario or str
        A :class:`Scenario` or the name of one of :data:`SCENARIOS`.
    filtered : bool
        Whether the HOCBF filter corrects ν̇.

    Returns
    -------
    flatnr.simulation.Simulation
        Its ``controller`` is "flat+barrier" or "flat"; with the filter, its ``barrier``
        holds h(t) (:func:`flatnr.conditions.barriers.values`).
    """
    scenario = get_scenario(scenario)
    if not isinstance(filtered, bool):
        raise ParameterError("filtered", f"give True or False, got {filtered!r}")
    return simulate(scenario.model, scenario.reference, scenario.alpha, scenario.T,
                    dt=scenario.dt, t_final=scenario.t_final,
                    barriers=scenario.barriers if filtered else None, **scenario.initial)
