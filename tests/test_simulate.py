"""The closed-loop simulator (flatnr.simulate): the paper's scenarios (§V), schemes, errors.

Fast mode: the paper runs to 100 s; the tracking tests here stop at 30 s and check
the error over [20, 30] s (the full-horizon numbers are in the book).
"""

import math

import numpy as np
import pytest
import sympy as sp

import flatnr
from flatnr.errors import ParameterError, TrajectoryError

FAST_T_FINAL = 30.0


@pytest.mark.parametrize("model, reference, bound", [
    ("unicycle", "sine", 1e-4), ("unicycle", "spiral", 1e-4),
    ("bicycle", "sine", 5e-3), ("bicycle", "spiral", 5e-2),
])
def test_paper_scenarios_track(model, reference, bound):
    """§V with the paper's α, T, Euler step and starts: |r - p| is small after 20 s.

    Seen on [20, 100] s: unicycle sine 1.6e-6 m, spiral 1.7e-5 m; bicycle sine
    1.5e-3 m, spiral 3.2e-2 m (the bicycle's T = 0.8 s horizon lags more).
    """
    setting = flatnr.paper.setting(model)
    result = flatnr.simulate(model, reference, setting.alpha, setting.T, t_final=FAST_T_FINAL)
    late = result.t >= 20
    assert result.error[late].max() < bound
    assert result.error[0] > 5


def test_result_contents():
    """The result's arrays agree with the definitions, computed here by hand."""
    T = 0.02
    result = flatnr.simulate("unicycle", "sine", 100.0, T, t_final=0.5)
    assert result.z_names == ("px", "py", "theta", "v")
    assert result.input_names == ("v", "omega")
    assert result.z.shape == (501, 4) and result.t[-1] == pytest.approx(0.5)
    px, py, theta, v = result.z.T
    reference = np.array([result.t / 5, 10 * np.sin(2 * np.pi * result.t / 50)]).T
    np.testing.assert_allclose(result.r, reference, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(result.error, np.hypot(*(reference - result.z[:, :2]).T))
    prediction = np.array([px + T * v * np.cos(theta), py + T * v * np.sin(theta)]).T
    np.testing.assert_allclose(result.prediction, prediction, rtol=1e-13)
    ahead = result.t + T
    np.testing.assert_allclose(result.prediction_error,
                               np.array([ahead / 5, 10 * np.sin(2 * np.pi * ahead / 50)]).T
                               - prediction, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(result.w[:, 2:], np.array([v * np.cos(theta),
                                                          v * np.sin(theta)]).T, rtol=1e-13)
    np.testing.assert_allclose(result.input("v"), v)
    theta_rate = np.diff(theta[-100:]) / result.dt
    np.testing.assert_allclose(result.input("omega")[-100:-1], theta_rate, rtol=1e-9, atol=1e-9)


def test_euler_is_the_plain_update():
    """z_{n+1} = z_n + dt F(t_n, z_n), t_n = n dt, bit for bit (the numba port relies on it)."""
    model, reference = flatnr.bicycle.model, flatnr.spiral()
    alpha, T, dt = 30.0, 0.8, 1e-3
    result = flatnr.simulate(model, reference, alpha, T, dt=dt, t_final=0.005)
    field = model.numeric.parts("flat")["field"]
    wheelbase = model.numeric.parameter_array
    z = (-12.0, -13.0, math.pi / 2, 1.0, 0.0, 0.0)
    for n in range(6):
        assert tuple(result.z[n]) == z
        derivative = field(*z, *reference.position(n * dt + T), alpha, T, *wheelbase)
        z = tuple(value + dt * rate for value, rate in zip(z, derivative, strict=True))


@pytest.mark.parametrize("model, alpha, T, initial", [
    ("unicycle", 100.0, 0.02, {"px0": 0.0, "py0": 0.0, "theta0": math.atan2(2 * math.pi / 5, 0.2),
                               "v0": math.hypot(0.2, 2 * math.pi / 5)}),
    ("bicycle", 30.0, 0.8, {"px0": 0.5, "py0": 0.5, "theta0": 0.3}),
])
def test_euler_converges_at_first_order(model, alpha, T, initial):
    """Euler minus DOP853 at 1 s: the error at dt/2 is half the error at dt."""
    errors = []
    for dt in (1e-3, 5e-4):
        runs = [flatnr.simulate(model, "sine", alpha, T, dt=dt, t_final=1.0, method=method,
                                **initial) for method in ("euler", "accurate")]
        errors.append(np.abs(runs[0].z[-1] - runs[1].z[-1]).max())
    assert 1e-7 < errors[1] < 1e-2
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.1)


def test_paper_transient_in_flat_coordinates():
    """From the paper's unicycle start, Euler hops over v = 0 in the first steps (θ and v
    then differ from DOP853 by a turn and a sign), yet w = Ψ(z) converges at first order."""
    errors = []
    for dt in (1e-3, 5e-4):
        runs = [flatnr.simulate("unicycle", "sine", 100.0, 0.02, dt=dt, t_final=1.0,
                                method=method) for method in ("euler", "accurate")]
        assert runs[0].singular_crossings and not runs[1].singular_crossings
        errors.append(np.abs(runs[0].w[-1] - runs[1].w[-1]).max())
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.1)


def test_controllers_by_name():
    """direct equals flat for the unicycle; modified tracks with a lag ~ |ṙ|/α."""
    runs = {name: flatnr.simulate("unicycle", "sine", 100.0, 0.02, t_final=2.0, controller=name)
            for name in ("flat", "direct", "modified")}
    np.testing.assert_allclose(runs["direct"].z, runs["flat"].z, rtol=1e-9, atol=1e-9)
    assert 1e-3 < runs["modified"].error[-1] < 3e-2


@pytest.mark.parametrize("model, reference", [("unicycle", "sine"), ("bicycle", "spiral")])
def test_direct_plus_extra_runs_like_flat(model, reference):
    """"direct+extra" through the compiled core reproduces "flat" to rounding (§III-C),
    while "direct" alone does not for the bicycle (its extra terms are not zero)."""
    setting = flatnr.paper.setting(model)
    runs = {name: flatnr.simulate(model, reference, setting.alpha, setting.T, t_final=3.0,
                                  controller=name)
            for name in ("flat", "direct+extra", "direct")}
    assert runs["direct+extra"].controller == "direct+extra"
    np.testing.assert_allclose(runs["direct+extra"].z, runs["flat"].z, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(runs["direct+extra"].inputs, runs["flat"].inputs,
                               rtol=1e-8, atol=1e-8)
    gap = np.abs(runs["direct"].z - runs["flat"].z).max()
    assert (gap < 1e-9) if model == "unicycle" else (gap > 1e-3)


def test_divergence_raises_with_time_and_state():
    """The literal printed bicycle formula diverges on the spiral: the error names the first
    non-finite quantity, when, and the last finite state."""
    with pytest.raises(TrajectoryError, match=r"diverged: \w+ became -?(inf|nan) at t = [\d.]+ s; "
                                              r"the last finite state, at t = [\d.]+ s: px = "
                                              ) as caught:
        flatnr.simulate("bicycle", "spiral", 30.0, 0.8, t_final=5.0, controller="paper")
    assert 0 < caught.value.time < 5 and caught.value.state.shape == (6,)
    assert np.all(np.isfinite(caught.value.state))


def _plain_function(t, order):
    return [[t, t]]


@pytest.mark.parametrize("arguments, parameter", [
    ({"alpha": 0.0}, "alpha"), ({"alpha": -1.0}, "alpha"), ({"alpha": math.nan}, "alpha"),
    ({"alpha": "fast"}, "alpha"), ({"alpha": True}, "alpha"), ({"alpha": None}, "alpha"),
    ({"T": 0.0}, "T"), ({"T": math.inf}, "T"), ({"T": np.bool_(True)}, "T"),
    ({"dt": 0.0}, "dt"), ({"dt": 0.05}, "dt"), ({"t_final": 0.0}, "t_final"),
    ({"t_final": math.nan}, "t_final"), ({"model": "tricycle"}, "model"),
    ({"model": None}, "model"), ({"reference": None}, "reference"),
    ({"reference": _plain_function}, "reference"),
    ({"reference": "circle"}, "reference"), ({"controller": "pid"}, "controller"),
    ({"method": "rk4"}, "method"), ({"a0": 1.0}, "a0"), ({"px0": math.nan}, "px0"),
    ({"px0": "1"}, "px0"), ({"v0": 0.0}, "v0"), ({"model": "bicycle", "v0": 0.0}, "v0"),
    ({"model": "bicycle", "delta0": math.pi / 2}, "delta0"),
    ({"reference": flatnr.constant([1.0, 1.0])}, "px0"),
    ({"dt": 0.01, "t_final": 0.005}, "t_final"),
    ({"dt": 1e-12, "t_final": 1e9}, "t_final, dt"),
    ({"alpha": 1e9, "method": "accurate", "t_final": 1.0}, "alpha"),
    ({"model": "bicycle", "reference": flatnr.Reference.from_expressions([flatnr.t])},
     "reference"),
])
def test_bad_arguments_name_the_parameter(arguments, parameter):
    """Every bad argument raises ParameterError naming the parameter, before any work."""
    call = {"model": "unicycle", "reference": "sine", "alpha": 100.0, "T": 0.02,
            "t_final": 0.01} | arguments
    with pytest.raises(ParameterError) as caught:
        flatnr.simulate(call.pop("model"), call.pop("reference"), call.pop("alpha"),
                        call.pop("T"), **call)
    assert caught.value.parameter == parameter
    assert str(caught.value).startswith(f"{parameter}: ")


def test_huge_runs_are_refused_with_the_memory_they_need():
    with pytest.raises(ParameterError, match=r"t_final / dt = 1e\+21 steps would need [\d.e+]+ "
                                             r"GiB of memory .*increase dt or reduce t_final"):
        flatnr.simulate("bicycle", "spiral", 30.0, 0.8, dt=1e-12, t_final=1e9)


def test_a_stiff_accurate_run_is_refused_quickly():
    """α = 1e9 would take DOP853 ~1e8 steps: refused with what to change, not run."""
    with pytest.raises(ParameterError, match="reduce alpha or t_final, or use method='euler'"):
        flatnr.simulate("bicycle", "spiral", 1e9, 0.8, t_final=1.0, method="accurate")


def test_overflowing_start_is_an_error_not_a_result():
    """px0 = 1e300: the first step overflows; the error names the component."""
    with pytest.raises(TrajectoryError, match=r"diverged: \w+ became"):
        flatnr.simulate("bicycle", "spiral", 30.0, 0.8, t_final=1.0, px0=1e300)


def test_derived_arrays_are_lazy_and_checked():
    """inputs, Ψ and the prediction are computed when read, once."""
    run = flatnr.simulate("bicycle", "sine", 30.0, 0.8, t_final=1.0)
    assert "inputs" not in vars(run)
    first = run.inputs
    assert run.inputs is first and "inputs" in vars(run)
    with pytest.raises(ParameterError, match="not a state; use one of px, py, theta, v, delta, a"):
        run.state("omega")


# --- cases a careless new user found -----------------------------------------------------

def test_a_zero_dimensional_array_is_a_number():
    run = flatnr.simulate("unicycle", "sine", np.array(100.0), np.float64(0.02), t_final=0.01)
    assert run.alpha == 100.0


@pytest.mark.parametrize("call, parameter", [
    (lambda: flatnr.simulate("unicycle", "sine", 100.0, 0.02, t_final=10**400), "t_final"),
    (lambda: flatnr.constant(1.0), "point"),
    (lambda: flatnr.constant(None), "point"),
    (lambda: flatnr.simulate_batch("unicycle", "sine", alpha=[], T=0.02, t_final=0.01),
     "alpha"),
    (lambda: flatnr.simulate_batch("unicycle", "sine", alpha=1.0, T=0.02, method="accurate"),
     "method"),
    (lambda: flatnr.Reference.from_expressions([sp.I * flatnr.t, 0]), "expressions"),
    (lambda: flatnr.Reference.from_expressions([sp.Function("f")(flatnr.t), 0]), "expressions"),
    (lambda: flatnr.simulate("unicycle", flatnr.Reference.from_callable(
        lambda t, order: [t], 2), 100.0, 0.02, t_final=0.01, px0=0.0, py0=0.0), "function"),
    (lambda: flatnr.unicycle.model.with_controller(
        "mine", sp.Matrix([sp.Function("g")(flatnr.t), 0])), "controls"),
    (lambda: flatnr.is_hurwitz(sp.Symbol("x") + 1), "poly"),
    (lambda: flatnr.simulate("unicycle", flatnr.constant([1.0, 1.0]), 100.0, 0.02), "px0"),
])
def test_careless_calls_raise_parameter_error(call, parameter):
    with pytest.raises(ParameterError) as caught:
        call()
    assert caught.value.parameter == parameter


def test_a_reference_undefined_on_the_way_is_a_trajectory_error():
    """sqrt(t - 1) is undefined before t = 1: the run stops with the reference named."""
    reference = flatnr.Reference.from_expressions([sp.sqrt(flatnr.t - 1), 0])
    with pytest.raises(TrajectoryError, match="reference 'reference' is not finite"):
        flatnr.simulate("unicycle", reference, 100.0, 0.02, t_final=0.01, px0=0.5, py0=0.5)


def test_threshold_of_long_chains_is_immediate():
    """k >= 4: P_0 is not Hurwitz, so no α works (decided without the Hurwitz determinants)."""
    assert flatnr.alpha_threshold(20, 0.5) == math.inf
    assert flatnr.alpha_threshold(3, 1.0) == pytest.approx(3 + 2 * math.sqrt(3))
