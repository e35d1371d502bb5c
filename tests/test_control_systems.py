"""flatnr.control_systems: the NR closed loop in python-control, and python-control's
flat trajectories as flatnr references.

The oracles are independent of the module: flatnr's own DOP853 run and python-control's
RK45 (a second integrator), sympy's exact Jacobian of the closed loop, central finite
differences, flatnr's linear NR analysis for the point mass, and ``SystemTrajectory.eval``
of the planned states and inputs (through a kinematic car written here).
"""

import math

import control
import control.flatsys as fs
import numpy as np
import pytest
import sympy as sp
from flatnr.control_systems import reference_from_trajectory, to_nlsys
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

import flatnr
from flatnr import ParameterError, TrajectoryError
from flatnr.symbols import reference_ahead

WHEELBASE = 3.0
"""The wheelbase of python-control's kinematic car example [m]."""
LANE_CHANGE = {"initial_state": [0.0, -2.0, 0.0], "initial_input": [10.0, 0.0],
               "final_state": [100.0, 2.0, 0.0], "final_input": [10.0, 0.0]}
"""python-control's lane change: from (0, -2, 0) to (100, 2, 0) at 10 m/s."""
DURATION = 10.0
"""The lane change's duration [s]."""


def _kincar_forward(x, u, params=None):
    """The flag [[x, ẋ, ẍ], [y, ẏ, ÿ]] of the kinematic car at the state and input (v̇ = 0)."""
    speed, steering = u
    turn = speed / WHEELBASE * math.tan(steering)
    return [np.array([x[0], speed * math.cos(x[2]), -speed * turn * math.sin(x[2])]),
            np.array([x[1], speed * math.sin(x[2]), speed * turn * math.cos(x[2])])]


def _kincar_reverse(zflag, params=None):
    """State (x, y, θ) and input (v, δ) from the flag (driving forwards)."""
    (x, dx, ddx), (y, dy, ddy) = zflag
    heading = math.atan2(dy, dx)
    speed = dx * math.cos(heading) + dy * math.sin(heading)
    normal = ddy * math.cos(heading) - ddx * math.sin(heading)
    return (np.array([x, y, heading]),
            np.array([speed, math.atan2(normal * WHEELBASE, speed**2)]))


def _kincar_update(t, x, u, params=None):
    speed, steering = u
    return np.array([speed * math.cos(x[2]), speed * math.sin(x[2]),
                     speed / WHEELBASE * math.tan(steering)])


@pytest.fixture(scope="module")
def kincar():
    """python-control's kinematic car (the kincar example), as a FlatSystem."""
    return fs.FlatSystem(_kincar_forward, _kincar_reverse, _kincar_update, name="kincar",
                         states=["x", "y", "theta"], inputs=["v", "delta"],
                         outputs=["x", "y", "theta"])


def _exact_jacobians(model, z, r_ahead, alpha, T):
    """sympy's ∂F/∂z and ∂F/∂r(t+T) of the flat closed loop at a point."""
    field = model.numeric.closed_loop_field("flat")
    ahead = reference_ahead(model.chain.m)
    values = {**dict(zip(model.chain.z, z, strict=True)),
              **dict(zip(ahead, r_ahead, strict=True)),
              flatnr.alpha: alpha, flatnr.T: T, **model.parameter_values}
    return [np.array(field.jacobian(variables).xreplace(values).evalf(), dtype=float)
            for variables in (model.chain.z, ahead)]


def _central_differences(model, z, r_ahead, alpha, T, step=1e-6):
    """∂F/∂z of ``model.numeric.closed_loop("flat")`` by central differences."""
    field = model.numeric.closed_loop("flat")
    columns = []
    for j in range(len(z)):
        h = step * max(1.0, abs(z[j]))
        shift = np.eye(len(z))[j] * h
        columns.append((np.array(field(*(z + shift), *r_ahead, alpha, T))
                        - np.array(field(*(z - shift), *r_ahead, alpha, T))) / (2 * h))
    return np.array(columns).T


# --- export: the closed loop as a NonlinearIOSystem -------------------------------------

@pytest.mark.parametrize("name, reference", [("unicycle", "sine"), ("unicycle", "spiral"),
                                             ("bicycle", "sine"), ("bicycle", "spiral")])
def test_response_agrees_with_the_accurate_simulation(name, reference):
    """python-control's RK45 at rtol = atol = 1e-10 on the system follows flatnr's DOP853
    run (rtol 1e-11) of the same loop over 3 s, the paper's gains and starts: states
    within 1e-8 (absolute and relative; about 1e-10 relative is measured), the outputs
    are the flat output Ψ(z)'s first block."""
    setting = flatnr.paper.setting(name)
    run = flatnr.simulate(name, reference, setting.alpha, setting.T, t_final=3.0,
                          method="accurate")
    system = to_nlsys(name, reference, setting.alpha, setting.T)
    assert system.ninputs == 0 and system.params == {"alpha": setting.alpha, "T": setting.T}
    assert system.state_labels == list(run.z_names)
    times = run.t[::10]
    response = control.input_output_response(system, times, X0=run.z[0],
                                             solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-10})
    assert response.success
    assert_allclose(response.states.T, run.z[::10], rtol=1e-8, atol=1e-8)
    assert_allclose(response.outputs.T, run.w[::10, :2], rtol=1e-8, atol=1e-8)


def test_linearize_is_the_jacobian_of_the_closed_loop():
    """At a random state and t = 1.3 s on the spiral, python-control's forward differences
    (step 1e-6) give sympy's exact ∂F/∂z to 1e-4 relative (4e-6 is measured), as do the
    central differences of the scalar closed loop; C = ∂h/∂z selects p_x, p_y."""
    model, setting = flatnr.bicycle.model, flatnr.paper.setting("bicycle")
    system = to_nlsys(model, "spiral", setting.alpha, setting.T)
    z = model.random_states(1, seed=3)[:, 0]
    time = 1.3
    r_ahead = flatnr.spiral().position(time + setting.T)
    linear = control.linearize(system, z, t=time)
    exact, _ = _exact_jacobians(model, z, r_ahead, setting.alpha, setting.T)
    differences = _central_differences(model, z, r_ahead, setting.alpha, setting.T)
    assert np.abs(exact).max() > 100.0
    assert np.all(np.abs(linear.A - exact) <= 1e-4 * (1 + np.abs(exact)))
    assert np.all(np.abs(linear.A - differences) <= 1e-4 * (1 + np.abs(differences)))
    assert_allclose(linear.C, np.eye(6)[:2], atol=1e-9)
    assert linear.B.shape == (6, 0)
    other_time = control.linearize(system, z, t=time + 5.0)
    assert np.abs(other_time.A - linear.A).max() > 1e-3


def test_reference_ahead_as_inputs():
    """With ``reference=None`` the inputs r[i] are r(t+T): the dynamics equal the loop's
    at that reference, and linearize's B is sympy's ∂F/∂r(t+T)."""
    model, setting = flatnr.bicycle.model, flatnr.paper.setting("bicycle")
    system = to_nlsys(model, None, setting.alpha, setting.T)
    assert system.input_labels == ["r[0]", "r[1]"]
    z = model.random_states(1, seed=5)[:, 0]
    r_ahead = np.array([0.7, -1.1])
    field = model.numeric.closed_loop("flat")
    assert_allclose(system.dynamics(0.0, z, r_ahead),
                    field(*z, *r_ahead, setting.alpha, setting.T), rtol=1e-14)
    linear = control.linearize(system, z, r_ahead)
    exact_z, exact_r = _exact_jacobians(model, z, r_ahead, setting.alpha, setting.T)
    assert np.all(np.abs(linear.A - exact_z) <= 1e-4 * (1 + np.abs(exact_z)))
    assert np.all(np.abs(linear.B - exact_r) <= 1e-4 * (1 + np.abs(exact_r)))
    assert np.abs(exact_r).max() > 1.0


def test_point_mass_equilibrium_is_the_linear_nr_loop(point_mass):
    """The unicycle and the bicycle have no equilibrium for a constant reference (ṗ = 0
    needs v = 0, the singular set); the point mass has z = (r, 0). find_eqpt finds it
    from a guess away from it, and linearize there gives flatnr.LinearNR's loop on the
    trivial chain (A, and B, C of its ``closed_loop``), which is Hurwitz for α = 4."""
    alpha, T, point = 4.0, 0.3, [1.5, -2.0]
    system = to_nlsys(point_mass, flatnr.constant(point), alpha, T)
    found = control.find_eqpt(system, [0.0, 0.0, 1.0, 1.0], return_result=True)
    assert found.result.success
    assert_allclose(found.states, [*point, 0.0, 0.0], atol=1e-9)
    loop = flatnr.LinearNR(*flatnr.trivial_system(2, 0), alpha, T).closed_loop()
    assert_allclose(control.linearize(system, found.states).A, loop.A, atol=1e-5)

    inputs = to_nlsys(point_mass, None, alpha, T)
    states, reference = control.find_eqpt(inputs, [0.0, 0.0, 1.0, 1.0], point)
    assert_allclose(states, [*point, 0.0, 0.0], atol=1e-9)
    assert_allclose(reference, point)
    linear = control.linearize(inputs, states, reference)
    assert_allclose(linear.A, loop.A, atol=1e-5)
    assert_allclose(linear.B, loop.B, atol=1e-5)
    assert_allclose(linear.C, loop.C[:2], atol=1e-9)
    assert np.all(np.linalg.eigvals(linear.A).real < 0)


def test_params_override_alpha_and_T():
    """``params={"alpha": …}`` of python-control gives the loop of that α; a bad value is
    refused by name, as the argument is."""
    system = to_nlsys("unicycle", "sine", 100.0, 0.02)
    other = to_nlsys("unicycle", "sine", 50.0, 0.05)
    z = [1.0, -2.0, 0.3, 1.5]
    assert_allclose(system.dynamics(0.7, z, [], params={"alpha": 50.0, "T": 0.05}),
                    other.dynamics(0.7, z, []), rtol=1e-14)
    assert np.abs(system.dynamics(0.7, z, []) - other.dynamics(0.7, z, [])).max() > 1.0
    with pytest.raises(ParameterError) as caught:
        control.input_output_response(system, [0.0, 0.1], X0=z, params={"alpha": -1.0})
    assert caught.value.parameter == "alpha"


def test_singular_state_raises_trajectory_error():
    """v = 0 is on the unicycle's singular set: the update names the state."""
    system = to_nlsys("unicycle", "sine", 100.0, 0.02)
    with pytest.raises(TrajectoryError, match="v = 0") as caught:
        system.dynamics(0.5, [0.0, 0.0, 0.0, 0.0], [])
    assert caught.value.time == 0.5


@pytest.mark.parametrize("arguments, parameter", [
    ({"model": "car"}, "model"),
    ({"reference": "circle"}, "reference"),
    ({"reference": flatnr.constant([1.0, 2.0, 3.0])}, "reference"),
    ({"alpha": -1.0}, "alpha"),
    ({"alpha": [1.0, 2.0]}, "alpha"),
    ({"T": "0.8"}, "T"),
    ({"T": 0.0}, "T"),
    ({"controller": "pid"}, "controller"),
    ({"name": ""}, "name"),
])
def test_bad_arguments_are_named(arguments, parameter):
    call = {"model": "bicycle", "reference": "sine", "alpha": 30.0, "T": 0.8, **arguments}
    with pytest.raises(ParameterError) as caught:
        to_nlsys(call.pop("model"), call.pop("reference"), call.pop("alpha"), call.pop("T"),
                 **call)
    assert caught.value.parameter == parameter


# --- import: a planned trajectory as a Reference ---------------------------------------

@pytest.mark.parametrize("basis", [fs.PolyFamily(8, DURATION), fs.BezierFamily(8, DURATION),
                                   fs.BSplineFamily([0.0, DURATION / 2, DURATION], 6)],
                         ids=["poly", "bezier", "bspline"])
def test_reference_follows_the_planned_lane_change(kincar, basis):
    """r, ṙ and r̈ of the Reference agree with SystemTrajectory.eval's states and inputs:
    r = (x, y), ṙ = v (cos θ, sin θ), r̈ · n = v² tan δ / b and r̈ · (cos θ, sin θ) = v̇
    (central differences of the planned v); r⃛ and r⁗ are the derivatives of r̈ and r⃛."""
    trajectory = fs.point_to_point(kincar, DURATION, **LANE_CHANGE, basis=basis)
    reference = reference_from_trajectory(trajectory, start=(0.0, -2.0))
    assert (reference.expressions is not None) == (not isinstance(basis, fs.BSplineFamily))
    assert reference.name == "kincar trajectory" and reference.start == (0.0, -2.0)
    times = np.linspace(0.0, DURATION, 41)
    states, inputs = trajectory.eval(times)
    heading, speed, steering = states[2], inputs[0], inputs[1]
    tangent = np.array([np.cos(heading), np.sin(heading)])
    flag = reference.derivatives(times, 4)
    assert_allclose(flag[0], states[:2], rtol=0, atol=1e-11)
    assert_allclose(flag[1], speed * tangent, rtol=0, atol=1e-11)
    normal = np.array([-np.sin(heading), np.cos(heading)])
    assert_allclose(np.sum(flag[2] * normal, axis=0), speed**2 * np.tan(steering) / WHEELBASE,
                    rtol=0, atol=1e-11)
    h = 1e-4
    speed_rate = (trajectory.eval(times + h)[1][0] - trajectory.eval(times - h)[1][0]) / (2 * h)
    assert_allclose(np.sum(flag[2] * tangent, axis=0), speed_rate, rtol=0, atol=1e-6)
    assert np.abs(flag[2]).max() > 0.1
    h = 1e-3
    for order in (3, 4):
        lower = reference.derivatives(times + h, order - 1)[-1] \
            - reference.derivatives(times - h, order - 1)[-1]
        assert_allclose(flag[order], lower / (2 * h), rtol=0,
                        atol=1e-5 * (1 + np.abs(flag[order]).max()))
    assert reference.position(2.5) == pytest.approx(tuple(trajectory.eval([2.5])[0][:2, 0]),
                                                    abs=1e-11)


def test_polynomial_reference_is_exact(kincar):
    """A PolyFamily plan of degree 7 gives r^(8) = 0 exactly (sympy's derivative)."""
    trajectory = fs.point_to_point(kincar, DURATION, **LANE_CHANGE,
                                   basis=fs.PolyFamily(8, DURATION))
    reference = reference_from_trajectory(trajectory, name="lane change")
    assert reference.name == "lane change" and reference.start is None
    assert np.all(reference.derivatives(np.linspace(0, DURATION, 5), 8)[8] == 0.0)
    assert sp.Poly(reference.expressions[1], flatnr.t).degree() <= 7


def test_bicycle_tracks_the_lane_change(kincar):
    """The flatnr bicycle with python-control's wheelbase (l = 3 m) tracks the planned
    lane change from 0.5 m beside it (paper gains α = 30, T = 0.8 s, until the plan's end
    minus T): its position is within 2 cm of the planned (x, y) of SystemTrajectory.eval
    after 3 s (1.3 cm is measured), and within 0.5 mm of the Euler run (0.17 mm measured)."""
    trajectory = fs.point_to_point(kincar, DURATION, **LANE_CHANGE,
                                   basis=fs.PolyFamily(6, DURATION))
    reference = reference_from_trajectory(trajectory)
    car = flatnr.bicycle.model.with_parameters(l=WHEELBASE)
    runs = [flatnr.simulate(car, reference, 30.0, 0.8, t_final=DURATION - 0.8, method=method,
                            px0=0.0, py0=-2.5, theta0=0.0, v0=10.0, delta0=0.0, a0=0.0)
            for method in ("accurate", "euler")]
    run = runs[0]
    samples = slice(None, None, 50)
    planned, _ = trajectory.eval(run.t[samples])
    deviation = np.linalg.norm(run.z[samples, :2] - planned[:2].T, axis=1)
    assert deviation[0] == pytest.approx(0.5)
    assert deviation[run.t[samples] >= 3.0].max() < 0.02
    assert_allclose(run.error[samples], deviation, atol=1e-10)
    assert np.abs(runs[1].z[:, :2] - run.z[:, :2]).max() < 5e-4


def test_reference_from_trajectory_refuses_bad_arguments(kincar):
    with pytest.raises(ParameterError) as caught:
        reference_from_trajectory(np.zeros(3))
    assert caught.value.parameter == "trajectory"
    trajectory = fs.point_to_point(kincar, DURATION, **LANE_CHANGE)
    with pytest.raises(ParameterError) as caught:
        reference_from_trajectory(trajectory, start=(0.0, -2.0, 1.0))
    assert caught.value.parameter == "start"
    with pytest.raises(ParameterError) as caught:
        reference_from_trajectory(trajectory, name=3)
    assert caught.value.parameter == "name"


# --- FlatModel.flatsys with point_to_point ---------------------------------------------

@pytest.mark.parametrize("name", ["unicycle", "bicycle"])
def test_flatsys_plan_satisfies_the_dynamics(name):
    """A point-to-point plan of ``model.flatsys()`` (a quarter turn over 5 s at 1 m/s):
    the planned z starts and ends where asked (1e-6), its derivative (central
    differences) is F(z, u̇_d) of model.numeric.field, and integrating the planned u̇_d
    through F (DOP853) reproduces the planned z (1e-6; about 6e-8 is measured)."""
    model = flatnr.get_model(name)
    extra = [0.0] * (len(model.chain.z) - 4)
    start, end = [0.0, 0.0, 0.0, 1.0, *extra], [5.0, 3.0, np.pi / 2, 1.0, *extra]
    system = model.flatsys()
    trajectory = fs.point_to_point(system, 5.0, start, [0.0, 0.0], end, [0.0, 0.0],
                                   basis=fs.PolyFamily(2 * (len(start) + 2), 5.0))
    times = np.linspace(0.0, 5.0, 401)
    z, controls = trajectory.eval(times)
    assert_allclose(z[:, 0], start, atol=1e-6)
    assert_allclose(z[:, -1], end, atol=1e-6)
    assert z[3].min() > 0.5
    field = model.numeric.field()
    h, inner = 1e-5, times[1:-1:8]
    rate = (trajectory.eval(inner + h)[0] - trajectory.eval(inner - h)[0]) / (2 * h)
    inner_z, inner_controls = trajectory.eval(inner)
    assert_allclose(rate, field(*inner_z, *inner_controls), rtol=0, atol=1e-6)
    planned_controls = CubicSpline(times, controls, axis=1)
    solution = solve_ivp(lambda time, state: field(*state, *planned_controls(time)),
                         (0.0, 5.0), z[:, 0], method="DOP853", t_eval=times, rtol=1e-11,
                         atol=1e-11)
    assert solution.success
    assert_allclose(solution.y, z, rtol=0, atol=1e-6)
