"""The numbers of a simulated run, computed once for every caller: the command line's
``summary.json`` (:func:`Summarize`), a campaign's record (``mm_drake.campaigns.metrics``),
the examples, the teleop session and the physics comparison.

- :func:`RunPeaks`: the posture error at the start and the end and its peak, the peaks of τ, of
  λ and of the base's speed, the smallest manipulability, the integrator's counts, which
  controller ran (with the QP's :func:`QpSummary`), and the joint-limit margin
  (:func:`WorstJointLimit`), each with its coordinates' names and units;
- :func:`Summarize`: those, the tail's peak error, the run's statistics and its limit report;
- :func:`JointLimitMargin` / :func:`WorstJointLimit`: the smallest distance of a joint to its
  limits over logged configurations (the robot's own ``position_limits``).

Units: SI (m, rad, N, N m, s).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import numpy.typing as npt

    from mm_drake.kinematics.model import MobileManipulatorModel
    from mm_drake.robots.robot import Robot
    from mm_drake.systems.closed_loop import SimulationResult

__all__ = ["JointLimitMargin", "QpSummary", "RunPeaks", "Summarize", "TAIL_WINDOW",
           "WorstJointLimit"]

#: The window [s] at the end of a run over which :func:`Summarize` takes the tail's peak error
#: (the whole run if shorter).
TAIL_WINDOW = 5.0


def WorstJointLimit(robot: Robot, q_samples: npt.ArrayLike) -> tuple[float | None, str | None]:
    """(margin, joint): the smallest distance (m or rad) of a coordinate of q with a limit
    (``robot.position_limits()``; the base's planar pose excluded) to its nearest limit over the
    samples (N × n; negative: past it), and that coordinate's name; (None, None) for a robot
    without limits."""
    model = robot.model
    lower, upper = robot.position_limits()
    Q = np.asarray(q_samples, dtype=float).reshape(-1, len(lower))
    base = set(model.base.pose_indices())
    limited = np.array([i for i in np.flatnonzero(np.isfinite(lower) | np.isfinite(upper))
                        if i not in base], dtype=int)
    if not limited.size or not len(Q):
        return None, None
    margins = np.minimum(Q[:, limited] - lower[limited], upper[limited] - Q[:, limited])
    worst = np.unravel_index(int(np.argmin(margins)), margins.shape)
    return float(margins[worst]), model.position_names()[int(limited[worst[1]])]


def JointLimitMargin(robot: Robot, q_samples: npt.ArrayLike) -> float:
    """:func:`WorstJointLimit`'s margin (m or rad; negative if a sample is outside its limits),
    inf for a robot without limits."""
    margin, _ = WorstJointLimit(robot, q_samples)
    return math.inf if margin is None else margin


def QpSummary(result: SimulationResult) -> dict | None:
    """For a run of the QP controller (``result.controller_records`` with the constraints'
    names): the control steps (``steps``), the fraction of them in which each constraint group
    had an active row (``active_fraction``, group -> fraction), the fraction relaxed
    (``relaxed_fraction``: some slack > 0) and the steps whose solve failed (``failed_steps``),
    and the median solve time [s] (``solve_time_median``); None for any other controller."""
    records = result.controller_records
    names = result.names.get("constraints")
    if records is None or names is None:
        return None
    active = records["active"]
    groups = sorted({name.split(":")[0] for name in names})
    return {
        "steps": int(len(records["t"])),
        "active_fraction": {g: float(np.mean(active[:, [i for i, n in enumerate(names)
                                                        if n.startswith(g + ":")]].any(axis=1)))
                            for g in groups},
        "relaxed_fraction": float(np.mean(records["status"][:, 0] == 1)),
        "failed_steps": int(np.sum(records["status"][:, 0] == 2)),
        "solve_time_median": float(np.median(records["solve_time"])),
    }


def _List(x) -> list:
    return [float(v) for v in np.asarray(x, dtype=float).ravel()]


def RunPeaks(result: SimulationResult, model: MobileManipulatorModel,
             robot: Robot | None = None) -> dict:
    """The numbers every summary of a run shares, JSON-ready, under one name each:

    ``initial_error``, ``final_error``, ``peak_error`` (max |r̃_i|), ``peak_tau`` (max |τ_j|),
    ``peak_lambda`` (max |λ_j|; [] without constraints), ``peak_base_speed`` (the base's
    reference point, |(ẋ, ẏ)| with q̇ = S(q) η), ``min_manipulability``, ``steps``,
    ``derivative_evaluations``, ``controller`` (``"analytic"`` or ``"qp"``), ``qp``
    (:func:`QpSummary`), and with ``robot`` ``joint_limit_margin`` / ``joint_limit_joint``
    (:func:`WorstJointLimit`). ``coordinates`` names the vectors' entries and ``units`` gives
    every number's SI unit (from ``result.units``)."""
    e = result.posture_error
    ix, iy, _ = model.base.pose_indices()
    base_speed = max((math.hypot(qdot[ix], qdot[iy]) for qdot in
                      (model.CalcQdot(q, eta) for q, eta in zip(result.q, result.eta))),
                     default=0.0)
    units = result.units
    task = list(result.names.get("posture_error", []))
    eta = list(result.names.get("eta", []))
    error_units = list(units.get("posture_error", ()))
    peaks = {
        "initial_error": _List(e[0]),
        "final_error": _List(e[-1]),
        "peak_error": _List(np.max(np.abs(e), axis=0)),
        "peak_tau": _List(np.max(np.abs(result.tau), axis=0)),
        "peak_lambda": (_List(np.max(np.abs(result.lambda_), axis=0))
                        if result.lambda_.size else []),
        "peak_base_speed": float(base_speed),
        "min_manipulability": float(np.min(result.manipulability)),
        "steps": int(result.stats["steps"]),
        "derivative_evaluations": int(result.stats["derivative_evaluations"]),
        "controller": result.stats.get("controller", "analytic"),
        "qp": QpSummary(result),
        "coordinates": {
            "initial_error": task, "final_error": task, "peak_error": task,
            "peak_tau": [f"tau_{n}" for n in eta],
            "peak_lambda": [f"lambda_{i}" for i in range(result.lambda_.shape[1])],
        },
        "units": {
            "initial_error": error_units, "final_error": error_units,
            "peak_error": error_units,
            "peak_tau": list(units.get("tau", ())),
            "peak_lambda": list(units.get("lambda", ())),
            "peak_base_speed": "m/s",
            "min_manipulability": units.get("manipulability", "?"),
            "steps": "count",
            "derivative_evaluations": "count",
            "qp": "s for solve_time_median; fractions of the control steps for *_fraction",
        },
    }
    if robot is not None:
        margin, joint = WorstJointLimit(robot, result.q)
        peaks["joint_limit_margin"], peaks["joint_limit_joint"] = margin, joint
        unit = list(units.get("q", ()))
        peaks["units"]["joint_limit_margin"] = (
            unit[model.position_names().index(joint)] if joint is not None and unit
            else "m or rad")
        peaks["units"]["joint_limit_joint"] = "the name of the coordinate (None: no limits)"
    return peaks


def Summarize(result: SimulationResult, model: MobileManipulatorModel,
              robot: Robot | None = None) -> dict:
    """Numbers worth printing, JSON-ready: :func:`RunPeaks` (with ``robot``: the joint-limit
    margin), the peak error over the run's tail (``peak_error_tail``: the last
    :data:`TAIL_WINDOW` s, or the whole run if shorter; ``tail_window`` says how long it was),
    the integrator's statistics (``duration``, ``wall_time``, ``real_time_factor``), under
    ``"controller"`` which controller ran (``kind``: ``"analytic"`` or ``"qp"``;
    ``control_period`` [s], None for the continuous law; for the QP its :func:`QpSummary` under
    ``"qp"``), and under ``"limits"`` the run's limit report (``LimitReport.AsDict``: the limits
    crossed, when first, by how much at most, each with its unit; the support margins).

    Every number's SI unit is in the sibling ``"units"`` dict under the same key (a list, one
    unit per coordinate, for the vectors), and the vectors' coordinates are named in
    ``"coordinates"``.
    """
    summary = RunPeaks(result, model, robot)
    e = result.posture_error
    tail = np.flatnonzero(result.times >= result.times[-1] - TAIL_WINDOW)
    summary["peak_error_tail"] = _List(np.max(np.abs(e[tail]), axis=0))
    summary["tail_window"] = float(result.times[-1] - result.times[tail[0]])
    summary["duration"] = float(result.stats["duration"])
    summary["wall_time"] = result.stats["wall_time"]
    summary["real_time_factor"] = result.stats["real_time_factor"]
    summary["controller"] = {"kind": summary["controller"],
                             "control_period": result.stats.get("control_period"),
                             "qp": summary.pop("qp")}
    summary["coordinates"]["peak_error_tail"] = summary["coordinates"]["final_error"]
    summary["units"].update({
        "peak_error_tail": summary["units"]["final_error"], "tail_window": "s",
        "duration": "s", "wall_time": "s",
        "real_time_factor": "simulated s per wall-clock s",
        "controller": ("s for control_period and qp.solve_time_median; fractions of the "
                       "control steps for qp's *_fraction"),
    })
    del summary["units"]["qp"]
    if result.limits is not None:
        # The run against the robot's limits (mm_drake.robots.limits.LimitReport), units inside.
        summary["limits"] = result.limits.AsDict()
        summary["units"]["limits"] = ("each crossing's own 'unit' (m, rad, m/s, rad/s, N, N m); "
                                      "s for its times; m for the support margins")
    return summary
