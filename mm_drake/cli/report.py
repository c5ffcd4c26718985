"""The summaries the commands print, one labelled line each (:func:`Line`): a run's
(:func:`PrintSummary`) and the QP's record of it (:func:`QpLines`)."""

from __future__ import annotations


def _Vector(values, units) -> str:
    if len(set(units)) == 1:
        return "[" + ", ".join(f"{x:+.3e}" for x in values) + f"] {units[0]}"
    return "[" + ", ".join(f"{x:+.3e} {u}" for x, u in zip(values, units)) + "]"


#: The width of the summaries' labels.
LABEL = 44


def Count(count: int, noun: str) -> str:
    """"1 file", "3 files"."""
    return f"{count} {noun}" if count == 1 else f"{count} {noun}s"


def Line(label: str, text: str) -> str:
    """``label``, padded to :data:`LABEL` characters, and ``text``."""
    return f"{label:<{LABEL}} {text}"


def QpLines(qp: dict | None) -> list[str]:
    """The QP's record of a run in words: which constraint groups were active in which share
    of the control steps, whether any step relaxed or failed, the median solve time."""
    if qp is None:
        return []
    groups = {g: f for g, f in qp["active_fraction"].items() if g != "dynamics"}
    active = ", ".join(f"{g} {100 * f:.1f} %" for g, f in groups.items()) or "none"
    relaxed = qp["relaxed_fraction"]
    return [
        Line(f"QP: steps with a constraint active ({qp['steps']} steps)", active),
        Line("QP: steps relaxed, failed solves",
            f"{100 * relaxed:.1f} % relaxed ({'some constraint gave way' if relaxed else 'none'}"
            f"), {qp['failed_steps']} failed"),
        Line("QP: median solve time", f"{qp['solve_time_median'] * 1e6:.0f} us"),
    ]


def PrintSummary(summary: dict) -> None:
    """A run's summary (``mm_drake.systems.run_metrics.Summarize``), one line per number."""
    u = summary["units"]
    duration, tail = summary["duration"], summary["tail_window"]
    print(Line("initial error r~(0)", _Vector(summary["initial_error"], u["initial_error"])))
    print(Line(f"final error r~(T), T = {duration:g} s",
               _Vector(summary["final_error"], u["final_error"])))
    window = ("over the whole run" if tail >= duration - 1e-9 else f"over the last {tail:g} s")
    print(Line(f"peak |r~| {window}", _Vector(summary["peak_error_tail"],
                                              u["peak_error_tail"])))
    print(Line("peak |tau|", _Vector(summary["peak_tau"], u["peak_tau"])))
    print(Line("peak base speed", f"{summary['peak_base_speed']:.3f} {u['peak_base_speed']}"))
    if summary["peak_lambda"]:
        print(Line("peak |lambda|", _Vector(summary["peak_lambda"], u["peak_lambda"])))
    print(Line("min manipulability sqrt(det(B B^T))",
               f"{summary['min_manipulability']:.4f} {u['min_manipulability']}"))
    if summary.get("joint_limit_joint") is not None:
        print(Line("min margin to joint limits",
                   f"{summary['joint_limit_margin']:.4f} {u['joint_limit_margin']} "
                   f"({summary['joint_limit_joint']})"))
    limits = summary.get("limits")
    if limits is not None:
        crossed = sorted({c["name"] for c in limits.get("crossings", [])})
        print(Line("limits of the description crossed",
                   ", ".join(crossed) + " (see summary.json 'limits')" if crossed else "none"))
    controller = summary["controller"]
    period = controller["control_period"]
    print(Line("controller", controller["kind"] + (f", every {period * 1e3:g} ms" if period
                                                    else ", continuous")))
    for line in QpLines(controller["qp"]):
        print(line)
    print(Line("integrator steps, derivative evaluations",
               f"{summary['steps']}, {summary['derivative_evaluations']}"))
    print(Line("simulation wall time, real-time factor",
               f"{summary['wall_time']:.2f} s, {summary['real_time_factor']:.1f}"))
