"""The rear-axle kinematic bicycle of the safety scenarios (:mod:`flatnr.paper.safety`).

State (p_x, p_y, θ, v, δ): the rear-axle position [m], the heading [rad], the speed of
the rear axle [m/s] and the front steering angle [rad]; inputs the acceleration a
[m/s²] and the steering rate ω_δ [rad/s]:

    ṗ_x = v cos θ,  ṗ_y = v sin θ,  θ̇ = v tan δ / (l_f + l_r),  v̇ = a,  δ̇ = ω_δ.

It is the model of §IV-B (eq. bicycle, :mod:`flatnr.models.bicycle`) with the wheelbase split
at the centre of gravity, l = l_f + l_r, as the MATLAB code of the safety scenarios
declares it (front and rear lengths 1.4 m and 1.6 m). The flat output is the rear-axle
position y = (p_x, p_y); Φ is the bicycle's with l = l_f + l_r (k = 1: ỹ = (y, ẏ),
ν = ÿ, the controls u̇_d = (ω_δ, ȧ)).
"""

import sympy as sp

from .bicycle import declare

l_f = sp.Symbol("l_f", positive=True)
l_r = sp.Symbol("l_r", positive=True)

model = declare("kinematic bicycle", l_f + l_r, {l_f: (1.4, "m"), l_r: (1.6, "m")})
"""The rear-axle kinematic bicycle, l_f = 1.4 m (front axle to centre of gravity) and
l_r = 1.6 m (centre of gravity to rear axle)."""
