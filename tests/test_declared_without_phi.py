"""A FlatModel declared without Φ derives it (flatnr.derivation) and behaves as the same
model declared with the paper's Φ: same chain, same closed loop at random states."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

import flatnr


@pytest.mark.parametrize("paper", [flatnr.unicycle.model, flatnr.bicycle.model],
                         ids=["unicycle", "bicycle"])
def test_derived_phi_gives_the_paper_model(paper):
    derived = flatnr.FlatModel(paper.name, states=paper.states, inputs=paper.inputs,
                               dynamics=paper.dynamics, flat_output=paper.flat_output,
                               parameters=paper.parameters)
    assert derived.chain.z == paper.chain.z and derived.chain.k == paper.chain.k
    assert derived.chain.controls == paper.chain.controls
    w = paper.random_flat_states(12, seed=5)
    assert_allclose(derived.numeric.phi(w), paper.numeric.phi(w), rtol=1e-10, atol=1e-12)
    z = paper.numeric.phi(w)
    r_ahead = np.ones((paper.chain.m, z.shape[1]))
    assert_allclose(derived.numeric.controls("flat", z, r_ahead, 3.0, 0.5),
                    paper.numeric.controls("flat", z, r_ahead, 3.0, 0.5), rtol=1e-9)


def test_a_model_declared_without_phi_tracks():
    """The README's kinematic car: declared without Φ, it tracks a circle."""
    import sympy as sp

    x, y, theta = sp.symbols("x y theta", real=True)
    v, delta = sp.Symbol("v", positive=True), sp.Symbol("delta", real=True)
    l = sp.Symbol("l", positive=True)  # noqa: E741
    car = flatnr.FlatModel("car", states=[x, y, theta], inputs=[v, delta],
                           dynamics=[v * sp.cos(theta), v * sp.sin(theta),
                                     v / l * sp.tan(delta)],
                           flat_output=[x, y], parameters={l: (3.0, "m")})
    circle = flatnr.Reference.from_expressions([20 * sp.cos(flatnr.t / 4),
                                                20 * sp.sin(flatnr.t / 4)])
    run = flatnr.simulate(car, circle, alpha=10.0, T=0.5, t_final=60.0, x0=21.0, y0=0.0,
                          theta0=1.6, v0=5.0)
    assert run.error[0] > 0.9 and run.error[-1] < 0.2
