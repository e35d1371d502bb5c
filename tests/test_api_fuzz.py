"""Property tests of the public simulate API with careless input (hypothesis).

Contract: a call returns a Simulation whose state and derived arrays are finite, or
raises ParameterError naming one of its arguments, or TrajectoryError; nothing else.
"""

import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

import flatnr

NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-50, max_value=50),
    st.integers(-3, 300), st.booleans(), st.none(), st.text(max_size=2),
    st.just(np.float64(0.5)), st.just([1.0]),
)
ARGUMENTS = {"alpha", "T", "dt", "t_final", "controller", "method", "model", "reference"}


def check(call):
    model, reference = call.pop("model"), call.pop("reference")
    alpha, T = call.pop("alpha"), call.pop("T")
    try:
        run = flatnr.simulate(model, reference, alpha, T, **call)
    except flatnr.ParameterError as error:
        assert error.parameter in ARGUMENTS | set(call) or "," in error.parameter, error
        assert str(error).startswith(f"{error.parameter}: ")
        return
    except flatnr.TrajectoryError as error:
        assert math.isfinite(error.time) or math.isnan(error.time)
        assert np.all(np.isfinite(error.state))
        return
    assert np.all(np.isfinite(run.z)) and len(run.t) >= 2
    for name in ("error", "inputs", "w", "prediction"):
        try:
            derived = getattr(run, name)
        except flatnr.TrajectoryError as error:
            assert "not finite" in str(error)
            continue
        assert np.all(np.isfinite(derived))


@settings(max_examples=60, deadline=None)
@given(alpha=NUMBERS, T=NUMBERS, dt=NUMBERS, t_final=NUMBERS,
       model=st.sampled_from(["unicycle", "bicycle", "car", None]),
       reference=st.sampled_from(["sine", "spiral", "circle", None]))
@example(alpha=30.0, T=0.8, dt=0.1, t_final=0.05, model="bicycle", reference="spiral")
@example(alpha=True, T=0.8, dt=1e-3, t_final=0.1, model="bicycle", reference="spiral")
@example(alpha=1e9, T=0.8, dt=1e-3, t_final=0.1, model="bicycle", reference="spiral")
def test_simulate_arguments(alpha, T, dt, t_final, model, reference):
    if isinstance(t_final, int | float) and not isinstance(t_final, bool):
        t_final = min(t_final, 0.2) if math.isfinite(t_final) else t_final
    if isinstance(dt, int | float) and not isinstance(dt, bool) and math.isfinite(dt):
        dt = max(dt, 1e-3)
    check({"model": model, "reference": reference, "alpha": alpha, "T": T, "dt": dt,
           "t_final": t_final})


@settings(max_examples=40, deadline=None)
@given(values=st.dictionaries(st.sampled_from(["px0", "py0", "theta0", "v0", "delta0", "a0",
                                                "omega0", "x0"]), NUMBERS, max_size=3),
       model=st.sampled_from(["unicycle", "bicycle"]),
       method=st.sampled_from(["euler", "accurate", "rk4"]),
       controller=st.sampled_from(list(flatnr.CONTROLLERS) + ["pid"]))
@example(values={"px0": 1e300}, model="bicycle", method="euler", controller="flat")
@example(values={"v0": 0.0}, model="unicycle", method="euler", controller="flat")
def test_simulate_initial_values(values, model, method, controller):
    setting = flatnr.paper.setting(model)
    check({"model": model, "reference": "sine", "alpha": setting.alpha, "T": setting.T,
           "t_final": 0.05, "method": method, "controller": controller, **values})
