"""The report ``simulate`` prints: a JSON document (:func:`summary`) or a few lines
(:func:`text`)."""

from ..system.references import REFERENCES

AFTER = 20.0
"""Start of the window of the maximum error (s): §V's transients are over by then."""


def summary(result, t_final, wall_time):
    """The summary of a :class:`flatnr.Simulation` (the ``--json`` document): the
    tracking error in ``error_unit``, the flat output's declared unit
    (:attr:`flatnr.FlatModel.error_unit`; null when it declares none); under real
    conditions also the time spent at each limit."""
    window = result.t >= AFTER
    document = {
        "model": result.model.name,
        "reference": result.reference.name,
        "parameters": {
            "alpha": result.alpha, "T": result.T, "dt": result.dt, "t_final": t_final,
            "controller": result.controller, "method": result.method,
            "initial_state": dict(zip(result.z_names, result.z[0].tolist(), strict=True)),
        },
        "error_unit": result.model.error_unit,
        "final_error": float(result.error[-1]),
        "max_error_after_20s": float(result.error[window].max()) if window.any() else None,
        "wall_time_s": wall_time,
    }
    if result.saturated:
        document["saturated_s"] = {name: float(seconds)
                                   for name, seconds in result.saturated.items()}
    return document


def text(document):
    """The human summary of :func:`summary`."""
    p = document["parameters"]
    late = document["max_error_after_20s"]
    unit = f" {document['error_unit']}" if document["error_unit"] else ""
    return "\n".join([
        f"{document['model']} tracking "
        + (f"the {document['reference']}" if document["reference"] in REFERENCES else
           f"r(t) = ({document['reference']})")
        + f": alpha = {p['alpha']:g}, "
        f"T = {p['T']:g}, dt = {p['dt']:g}, t_final = {p['t_final']:g} s, "
        f"{p['controller']} controller, {p['method']}",
        "start: " + ", ".join(f"{name} = {value:g}" for name, value in p["initial_state"].items()),
        f"final error {document['final_error']:.3g}{unit}, max error after {AFTER:g} s "
        + (f"n/a (t_final < {AFTER:g} s)" if late is None else f"{late:.3g}{unit}"),
        *([] if "saturated_s" not in document else [
            "saturated: " + ", ".join(f"{name} {seconds:.3g} s" for name, seconds
                                      in document["saturated_s"].items())]),
        *([] if "noise_seed" not in document else [f"noise seed {document['noise_seed']}"]),
        f"wall time {document['wall_time_s']:.3g} s",
    ])

