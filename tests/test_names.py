"""One naming rule for states and inputs (flatnr.system.names), plain executors, and the
start checks of the real conditions."""

import concurrent.futures

import numpy as np
import pytest
import sympy as sp

import flatnr
from flatnr.models import bicycle, trailer
from flatnr.system import names

SPIRAL = {"alpha": 30.0, "T": 0.8, "t_final": 2.0, "dt": 1e-2}


def test_a_name_with_or_without_underscores_or_the_symbol_is_one_component():
    components = (bicycle.p_x, bicycle.omega_delta, bicycle.theta)
    for key in ("p_x", "px", bicycle.p_x):
        assert names.find(key, components, "limits", "a state") is bicycle.p_x
    for key in ("omega_delta", "omegadelta", bicycle.omega_delta):
        assert names.find(key, components, "limits", "an input") is bicycle.omega_delta
    with pytest.raises(flatnr.ParameterError, match="'p_y' is not a state; use one of p_x"):
        names.find("p_y", components, "limits", "a state")
    with pytest.raises(flatnr.ParameterError, match="is not"):
        names.find(sp.Symbol("p_x"), components, "limits", "a state")  # other assumptions


def test_two_components_that_differ_by_underscores_alone_are_refused_as_ambiguous():
    a, b = sp.symbols("a_b ab", real=True)
    assert names.find("a_b", (a, b), "limits", "a state") is a
    with pytest.raises(flatnr.ParameterError, match="names more than one"):
        names.find("a__b", (a, b), "limits", "a state")


def test_limits_and_noise_take_every_spelling_and_give_the_same_run():
    runs = [flatnr.simulate("bicycle", "spiral", **SPIRAL, seed=3,
                            limits={key: (-0.5, 0.5)}, noise={state: 0.01})
            for key, state in (("omega_delta", "px"), ("omegadelta", "p_x"),
                               (bicycle.omega_delta, bicycle.p_x))]
    for run in runs[1:]:
        np.testing.assert_array_equal(run.z, runs[0].z)
    assert list(runs[2].saturated) == ["omega_delta"]


def test_initial_keywords_with_underscores_are_the_same_keywords():
    plain = flatnr.simulate("bicycle", "spiral", **SPIRAL, px0=-11.0, theta0=1.5)
    spelled = flatnr.simulate("bicycle", "spiral", **SPIRAL, p_x0=-11.0, theta0=1.5)
    np.testing.assert_array_equal(plain.z, spelled.z)
    with pytest.raises(flatnr.ParameterError, match="a second time") as caught:
        flatnr.simulate("bicycle", "spiral", **SPIRAL, px0=-11.0, p_x0=-11.0)
    assert caught.value.parameter == "p_x0"
    assert names.initial_keyword(trailer.model.states[-1]) == "theta10"


def test_a_limited_state_that_starts_outside_its_limits_is_refused():
    with pytest.raises(flatnr.ParameterError, match="outside the limits") as caught:
        flatnr.simulate("bicycle", "spiral", **SPIRAL, limits={"v": (2.0, 10.0)}, v0=1.0)
    assert caught.value.parameter == "v0"
    with pytest.raises(flatnr.ParameterError) as caught:
        flatnr.simulate_batch("bicycle", "spiral", **SPIRAL, limits={"v": (2.0, 10.0)},
                              v0=[3.0, 1.0])
    assert caught.value.parameter == "v0"


def test_simulate_batch_refuses_a_window_after_the_end():
    with pytest.raises(flatnr.ParameterError) as caught:
        flatnr.simulate_batch("bicycle", "spiral", **SPIRAL, after=3.0)
    assert caught.value.parameter == "after"


def test_a_plain_process_pool_after_a_serial_run_gives_the_serial_result():
    """A forked worker of a parent whose parallel batch kernel already ran (GNU OpenMP threads)
    runs its runs one after another, and gives the same numbers."""
    arguments = {**SPIRAL, "px0": np.linspace(-13.0, -11.0, 4)}
    serial = flatnr.simulate_batch("bicycle", "spiral", **arguments)
    with concurrent.futures.ProcessPoolExecutor(2) as executor:
        pooled = flatnr.simulate_batch("bicycle", "spiral", executor=executor, chunk=2,
                                       **arguments)
        table = flatnr.monte_carlo("bicycle", "spiral", runs=4, seed=1, executor=executor,
                                   initial={"px0": 0.5}, **SPIRAL)
    np.testing.assert_array_equal(pooled.final_error, serial.final_error)
    np.testing.assert_array_equal(pooled.max_error, serial.max_error)
    assert table.equals(flatnr.monte_carlo("bicycle", "spiral", runs=4, seed=1,
                                           initial={"px0": 0.5}, **SPIRAL))


def test_monte_carlo_with_an_expression_reference_says_how_to_draw_its_start():
    reference = flatnr.Reference.from_expressions([flatnr.t, sp.Integer(0)])
    arguments = {"alpha": 30.0, "T": 0.8, "t_final": 1.0, "dt": 1e-2, "runs": 2, "seed": 0}
    with pytest.raises(flatnr.ParameterError, match=r"give px0 as \(low, high\)") as caught:
        flatnr.monte_carlo("bicycle", reference, initial={"px0": 0.5}, py0=0.0, **arguments)
    assert caught.value.parameter == "px0"
    table = flatnr.monte_carlo("bicycle", reference, initial={"px0": (-0.5, 0.5)}, py0=0.0,
                               **arguments)
    assert ((table["px0"] >= -0.5) & (table["px0"] <= 0.5)).all()


def test_every_module_of_the_api_page_is_an_attribute_of_the_package():
    for name in ("barriers", "commonroad", "comparison", "baselines", "safety",
                 "tracking_tasks", "kincar", "pvtol", "trailer", "delay", "plants",
                 "kernels", "linear", "control_systems"):
        module = getattr(flatnr, name)
        assert module.__name__.startswith("flatnr.")
    assert flatnr.baselines.get("stanley").name == "stanley"
    assert flatnr.comparison.run is flatnr.comparison.study.run


def test_a_misspelt_keyword_is_named_with_the_keyword_it_resembles():
    with pytest.raises(flatnr.ParameterError, match=r"did you mean the keyword limits=") as caught:
        flatnr.simulate("bicycle", "spiral", **SPIRAL, limts={"a": (-1.0, 1.0)})
    assert caught.value.parameter == "limts"


def test_the_delay_analysis_refuses_a_chain_order_it_would_not_finish():
    for function in (flatnr.delay.quasi_polynomial, flatnr.delay.crossing_frequencies,
                     flatnr.delay.crossing_delays, flatnr.delay.delay_margin):
        with pytest.raises(flatnr.ParameterError, match="give k <= 20") as caught:
            function(10**6, 5.0, 0.5)
        assert caught.value.parameter == "k"
