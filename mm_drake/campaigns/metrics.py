"""One run of a campaign: build, simulate, and reduce the logs to metrics (a record of plain
data, one line of the results file).

:func:`RunOne` never raises for a failed run: a scenario the drawn values make invalid, a
divergence (a NaN/inf signal, or an error beyond :data:`DIVERGENCE_POSITION_ERROR`), a budget
used up, or any other exception is recorded with its kind and message (``status =
"failed"``), and the campaign goes on.

A record (see :func:`RunOne`) holds ``index``, ``seed``, ``parameters`` (the varied fields'
values), ``status``, ``success``, ``failed_criteria``, ``failure``, the metrics, ``scenario``
(every field of the run's scenario, to rerun it alone) and ``timing`` (the run's wall-clock
and CPU times, the simulation's wall-clock time, the worker's host and pid: the only part that
differs from machine to machine and run to run).

Metrics (over the logged samples; SI units; vectors have one entry per coordinate, named in
``coordinates``; in ``runs.jsonl``, strict JSON, a metric that is not finite is null, e.g.
``max_condition_number`` at an exact singularity, and reads back as NaN in
:meth:`~mm_drake.campaigns.results.Results.Column`):

- ``initial_error``, ``final_error``, ``peak_error`` (max |r̃_i|), and the norms of their
  position (m) and angular (rad) parts: ``final_position_error``, ``final_angle_error``,
  ``peak_position_error``, ``peak_angle_error``, ``tail_position_error``,
  ``tail_angle_error`` (the largest over [``criteria.settle_by``, T], or the final one);
- ``settling_time`` [s]: from when on both norms stay within the criteria's tolerances (None if
  the final sample is outside);
- ``peak_tau`` (max |τ_i|), ``tau_limit_active`` (a |τ_i| went past ``criteria.tau_limit``;
  None without a limit), ``peak_lambda`` (max |λ_j|);
- ``min_manipulability`` (√det(B Bᵀ)), ``singularity_damping_active`` (it went below the
  controller's damping threshold w₀, where B⁺ is damped), ``max_condition_number`` (of B:
  also large where a task coordinate is singular, e.g. RPY at pitch ±π/2, where √det(B Bᵀ)
  grows instead), ``max_constraint_violation``
  (max ‖Aᵀ q̇‖ with q̇ = S(q) η: round-off, the constraint holds by construction);
- ``joint_limit_margin`` [m or rad] and ``joint_limit_joint``: the smallest distance of a joint
  with URDF limits (the base's planar pose excluded) to its nearest limit over the run
  (negative: past it), and which joint (None for a robot without limits);
- ``steps``, ``derivative_evaluations``; ``controller`` (``"analytic"`` or ``"qp"``) and, for
  the QP, ``qp``: the fraction of control steps each constraint group was active in, the
  fraction relaxed, the failed solves and the median solve time (``QpSummary``; None else);
- with ``metrics = ["model_error_bound"]``: ``bound_*`` (:func:`ModelErrorBound`).
"""

from __future__ import annotations

import math
import os
import re
import socket
import time
import traceback
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.control.gains import FreeErrorResponse
from mm_drake.files import JsonReady
from mm_drake.systems.run_metrics import RunPeaks

if TYPE_CHECKING:
    from mm_drake.campaigns.campaign import Criteria, RunTask
    from mm_drake.scenarios.scenario import Scenario
    from mm_drake.systems.closed_loop import ClosedLoop, SimulationResult

__all__ = ["DIVERGENCE_POSITION_ERROR", "FAILURE_KINDS", "ModelErrorBound", "RunOne",
           "SummarizeResult"]

#: A run whose position error norm exceeds this [m] (or whose angular error norm exceeds 10 π
#: rad) is recorded as diverged.
DIVERGENCE_POSITION_ERROR = 10.0
_DIVERGENCE_ANGLE_ERROR = 10.0 * math.pi

#: Kinds of failure a record may carry.
FAILURE_KINDS = {
    "invalid": "the drawn values make an invalid scenario (e.g. a negative mass scale)",
    "divergence": "a NaN or inf signal, or a posture error beyond the divergence bound",
    "budget": "the run used up its budget of derivative evaluations or wall-clock time",
    "exception": "any other error while building or simulating",
    "worker_lost": "the worker process running it died, more times than retries allow",
}

# Per process: robots by (spec, options), so that a worker builds each robot (and its
# generated code) once for all its runs.
_ROBOTS = {}


def _Robot(scenario):
    key = (scenario.robot, repr(sorted(scenario.robot_options.items())))
    robot = _ROBOTS.get(key)
    if robot is None:
        robot = _ROBOTS[key] = scenario.MakeRobot()
    return robot


def _SettleFrom(times, criteria) -> int:
    """The first sample of the tail window [settle_by, T] (the last sample without
    ``settle_by``)."""
    if criteria.settle_by is None:
        return len(times) - 1
    return min(int(np.searchsorted(times, criteria.settle_by * (1.0 - 1e-12))), len(times) - 1)


def _MaxConstraintViolation(model, result) -> float:
    """max over the samples of ‖A(q)ᵀ q̇‖, q̇ = S(q) η (the model's own A and S rows)."""
    from mm_drake.kinematics.scalar import FLOAT

    if model.num_constraints() == 0:
        return 0.0
    worst = 0.0
    for q, eta in zip(result.q.tolist(), result.eta.tolist()):
        qdot = [sum(a * b for a, b in zip(row, eta)) for row in model.SRows(q, FLOAT)]
        A = model.ARows(q, FLOAT)  # n rows of k
        residual = [sum(A[i][j] * qdot[i] for i in range(len(qdot))) for j in range(len(A[0]))]
        worst = max(worst, math.sqrt(sum(r * r for r in residual)))
    return worst


def _MaxConditionNumber(model, result) -> float:
    """max over the samples of cond(B) = σ_max/σ_min of the task Jacobian B(q) (p × m): large
    near a singularity of the arm (σ_min → 0) and near one of the task's coordinates (an RPY
    pose at pitch ±π/2, where σ_max → ∞ while √det(B Bᵀ) grows)."""
    task_kinematics = model.TaskKinematicsFunction()
    p, m = model.num_task_coordinates(), model.num_actuators()
    zeros = [0.0] * m
    worst = 0.0
    for q in result.q.tolist():
        sigma = np.linalg.svd(np.reshape(task_kinematics(q, zeros)[1], (p, m)),
                              compute_uv=False)
        worst = max(worst, math.inf if sigma[-1] == 0.0 else float(sigma[0] / sigma[-1]))
    return worst


def _Norms(e, units):
    """Per-sample Euclidean norms of the position (m) and angular (rad) columns of ``e``."""
    pos = [i for i, u in enumerate(units) if u == "m"]
    ang = [i for i, u in enumerate(units) if u == "rad"]
    position = np.linalg.norm(e[:, pos], axis=1) if pos else np.zeros(len(e))
    angle = np.linalg.norm(e[:, ang], axis=1) if ang else np.zeros(len(e))
    return position, angle


def _List(x):
    return [float(v) for v in np.asarray(x, dtype=float).ravel()]


def SummarizeResult(scenario: Scenario, closed_loop: ClosedLoop, result: SimulationResult,
                    criteria: Criteria) -> tuple[dict, list[str]]:
    """The metrics of one simulated run (see the module docstring) and the criteria it fails:
    returns ``(metrics, failed_criteria)``."""
    model = closed_loop.model
    times = result.times
    e = result.posture_error
    units = tuple(result.units.get("posture_error", ()))
    position, angle = _Norms(e, units)
    settle_from = _SettleFrom(times, criteria)
    inside = (position <= criteria.position_tolerance) & (angle <= criteria.angle_tolerance)
    if inside[-1]:
        outside = np.flatnonzero(~inside)
        settling_time = 0.0 if outside.size == 0 else float(times[outside[-1] + 1])
    else:
        settling_time = None
    peaks = RunPeaks(result, model, closed_loop.robot)
    peak_tau = np.asarray(peaks["peak_tau"])
    tau_limit_active = None
    if criteria.tau_limit is not None:
        limit = np.broadcast_to(np.asarray(criteria.tau_limit, dtype=float), peak_tau.shape)
        tau_limit_active = bool(np.any(peak_tau > limit))
    threshold = closed_loop.controller.singularity_damping.threshold
    margin = peaks["joint_limit_margin"]
    metrics = {
        "initial_error": peaks["initial_error"],
        "final_error": peaks["final_error"],
        "peak_error": peaks["peak_error"],
        "final_position_error": float(position[-1]),
        "final_angle_error": float(angle[-1]),
        "peak_position_error": float(np.max(position)),
        "peak_angle_error": float(np.max(angle)),
        "tail_position_error": float(np.max(position[settle_from:])),
        "tail_angle_error": float(np.max(angle[settle_from:])),
        "settling_time": settling_time,
        "peak_tau": peaks["peak_tau"],
        "tau_limit_active": tau_limit_active,
        "peak_lambda": peaks["peak_lambda"],
        "min_manipulability": peaks["min_manipulability"],
        "singularity_damping_active": bool(peaks["min_manipulability"] < threshold),
        "max_condition_number": _MaxConditionNumber(model, result),
        "max_constraint_violation": _MaxConstraintViolation(model, result),
        "joint_limit_margin": margin,
        "joint_limit_joint": peaks["joint_limit_joint"],
        "steps": peaks["steps"],
        "derivative_evaluations": peaks["derivative_evaluations"],
        "controller": peaks["controller"],
        "qp": peaks["qp"],
        "coordinates": {"error": list(result.names.get("posture_error", [])),
                        "error_units": list(units),
                        "tau": list(model.actuator_velocity_names())},
    }
    failed = []
    if not (metrics["tail_position_error"] <= criteria.position_tolerance
            and metrics["tail_angle_error"] <= criteria.angle_tolerance):
        failed.append("tracking")
    if tau_limit_active:
        failed.append("tau_limit")
    if criteria.min_manipulability is not None and metrics["min_manipulability"] < (
            criteria.min_manipulability):
        failed.append("manipulability")
    if criteria.min_joint_limit_margin is not None and margin is not None and margin < (
            criteria.min_joint_limit_margin):
        failed.append("joint_limits")
    return metrics, failed


# ---- the model-error bound -----------------------------------------------------------------

def _L1NormOfImpulseResponse(kp, kd) -> float:
    """∫₀^∞ |h(t)| dt for h the impulse response of 1/(λ² + k_d λ + k_p), in closed form:
    1/k_p when h does not change sign (ζ >= 1); for ζ < 1, with σ = k_d/2 and ω the damped
    frequency, h = e^{-σt} sin(ωt)/ω and the half-periods sum to
    (1 + x) / (k_p (1 − x)), x = e^{-σπ/ω}."""
    sigma = 0.5 * kd
    disc = kp - sigma * sigma
    if disc <= 0.0:
        return 1.0 / kp
    omega = math.sqrt(disc)
    x = math.exp(-sigma * math.pi / omega)
    return (1.0 + x) / (kp * (1.0 - x))


#: The bound holds when |r̃_i(t)| <= (1 + margin) b_i(t) + tolerance at every sample: 2 % for
#: sup|d| taken over the logged samples only (as the closed-loop test of the same bound), and
#: the integrator's error (accuracy 1e-6: a perfect model tracks to < 1e-6).
BOUND_SAMPLING_MARGIN = 0.02
BOUND_INTEGRATION_TOLERANCE = 1e-6


def ModelErrorBound(scenario: Scenario, closed_loop: ClosedLoop, result: SimulationResult,
                    settle_from: int) -> dict:
    """The bound on the posture error of a controller whose every mass and inertia is s times
    the plant's (``controller_mass_scale`` s; gains K_p, K_d diagonal).

    With the controller's τ = s (m + M a), the plant's η̇ = s a + (s − 1) M⁻¹ m and B a = v (B⁺
    exact: the singularity damping inactive), each coordinate's error obeys

        r̃̈_i + s k_d,i r̃̇_i + s k_p,i r̃_i = (1 − s) d_i(t),   d = r̈_d − Ḃη + B M⁻¹ m

    (the plant's M, m, evaluated at the logged states), so, from r̃(0) and r̃̇(0),

        |r̃_i(t)| <= |y_i(t)| + |1 − s| ‖h_i‖₁ sup|d_i| = b_i(t),

    y_i the free response and h_i the impulse response of 1/(λ² + s k_d,i λ + s k_p,i).

    One step earlier in the same chain of inequalities, |∫ h_i(t − τ) d_i(τ) dτ| <=
    (|h_i| * |d_i|)(t) gives the tighter

        b_i^conv(t) = |y_i(t)| + |1 − s| (|h_i| * |d_i|)(t),

    which forgets the initial transient's large d as h_i decays (computed by the trapezoid rule
    on the logged samples when they are evenly spaced).

    Returns ``bound_l1_norm`` (‖h_i‖₁), ``bound_sup_d``, ``bound_forced`` (|1 − s| ‖h_i‖₁
    sup|d_i|: what b tends to once the initial error has decayed) and, for b (``bound_``) and
    b^conv (``bound_convolution_``): ``*_ratio`` (max over t, i of |r̃_i| / ((1 + margin) b_i
    + tolerance): <= 1 where the bound holds), ``*_holds``, and ``*_tail_position_error`` and
    ``*_tail_angle_error`` (the norms of the bound over the tail window: bounds on
    ``tail_position_error`` and ``tail_angle_error``).
    """
    from mm_drake.control.gains import ValidateGain

    model = closed_loop.model
    p = model.num_task_coordinates()
    s = float(scenario.controller_mass_scale)
    Kp, Kd = scenario.Gains()
    Kp, Kd = ValidateGain("Kp", Kp, p), ValidateGain("Kd", Kd, p)
    if np.any(Kp != np.diag(np.diag(Kp))) or np.any(Kd != np.diag(np.diag(Kd))):
        raise ValueError("the model-error bound needs diagonal gains Kp and Kd (one decoupled "
                         "error equation per coordinate)")
    kp, kd = np.diag(Kp) * s, np.diag(Kd) * s
    # B M⁻¹ m = −B η̇₀ with η̇₀ the plant's η̇ at τ = 0: d = r̈_d − (Ḃη + B η̇₀), from the
    # plant's and the model's generated functions.
    plant_dynamics = closed_loop.plant_dynamics
    n, m = model.num_positions(), model.num_actuators()
    derivative = plant_dynamics.StateDerivativeFunction()
    workspace = plant_dynamics.CreateWorkspace()
    task_kinematics = model.TaskKinematicsFunction()
    zeros = [0.0] * m
    d = np.empty_like(result.rddot_d)
    for k, (q, eta) in enumerate(zip(result.q.tolist(), result.eta.tolist())):
        etadot0 = derivative(workspace, q, eta, zeros)[n:]
        _, B, Bdot_eta = task_kinematics(q, eta)
        B = np.reshape(B, (p, m))
        d[k] = result.rddot_d[k] - np.asarray(Bdot_eta) - B @ np.asarray(etadot0)
    sup_d = np.max(np.abs(d), axis=0)
    l1 = np.array([_L1NormOfImpulseResponse(kp[i], kd[i]) for i in range(p)])
    forced = abs(1.0 - s) * l1 * sup_d
    t = result.times
    e, ed = result.posture_error, result.posture_error_rate
    free = np.column_stack([np.abs(FreeErrorResponse(t, e[0, i], ed[0, i], kp[i], kd[i]))
                            for i in range(p)])
    units = tuple(result.units.get("posture_error", ()))
    out = {"bound_l1_norm": _List(l1), "bound_sup_d": _List(sup_d),
           "bound_forced": _List(forced)}
    bounds = {"bound": free + forced}
    # The same inequality one step earlier: |∫ h(t − τ) d(τ) dτ| <= (|h| * |d|)(t), the
    # convolution by the trapezoid rule on the (evenly spaced) logged samples; it forgets the
    # initial transient's d as h decays.
    steps = np.diff(t)
    if t.size > 2 and np.all(np.abs(steps - steps[0]) <= 1e-9 * steps[0]):
        dt = float(steps[0])
        convolution = np.empty_like(free)
        for i in range(p):
            h = np.abs(FreeErrorResponse(t, 0.0, 1.0, kp[i], kd[i]))
            g = np.abs(d[:, i])
            full = np.convolve(h, g)[:t.size]
            # Trapezoid weights: half at both ends of each integral (h(0) = 0 for the first).
            convolution[:, i] = dt * (full - 0.5 * h * g[0] - 0.5 * h[0] * g)
        bounds["bound_convolution"] = free + abs(1.0 - s) * convolution
    for name, bound in bounds.items():
        allowed = (1.0 + BOUND_SAMPLING_MARGIN) * bound + BOUND_INTEGRATION_TOLERANCE
        ratio = float(np.max(np.abs(e) / allowed))
        position, angle = _Norms(bound, units)
        out.update({f"{name}_ratio": ratio, f"{name}_holds": bool(ratio <= 1.0),
                    f"{name}_tail_position_error": float(np.max(position[settle_from:])),
                    f"{name}_tail_angle_error": float(np.max(angle[settle_from:]))})
    return out


# ---- one run ---------------------------------------------------------------------------------

def _Failure(kind, err) -> dict:
    return {"kind": kind, "type": type(err).__name__,
            "message": " ".join(str(err).split()) or type(err).__name__}


_NON_FINITE = re.compile(r"\b(non-finite|not finite|nan|inf)\b")


def _Classify(err) -> str:
    from mm_drake.systems.closed_loop import SimulationBudgetError

    if isinstance(err, SimulationBudgetError):
        return "budget"
    if _NON_FINITE.search(str(err).lower()):
        return "divergence"  # the systems' checks name NaN/inf signals ("non-finite tau")
    return "exception"


def _Timing(start, **extra) -> dict:
    start_wall, start_cpu = start
    return {"wall_time": time.perf_counter() - start_wall,
            "cpu_time": time.process_time() - start_cpu, "host": socket.gethostname(),
            "pid": os.getpid(), **extra}


def RunOne(task: RunTask) -> dict:
    """Runs the campaign run ``task`` (a :class:`~mm_drake.campaigns.campaign.RunTask`) and
    returns its record (module docstring); never raises for a failure of the run."""
    from mm_drake.campaigns.distributions import SetField
    from mm_drake.scenarios.scenario import Scenario

    start = (time.perf_counter(), time.process_time())
    record = {"index": task.index, "seed": task.seed, "parameters": JsonReady(task.parameters),
              "status": "failed", "success": False, "failed_criteria": [], "failure": None,
              "scenario": None}
    try:
        data = task.scenario.AsDict()
        for path, value in task.parameters.items():
            data = SetField(data, path, value)
        scenario = Scenario(**data)
    except ValueError as err:
        record["failure"] = _Failure("invalid", err)
        record["timing"] = _Timing(start)
        return record
    record["scenario"] = JsonReady(scenario.AsDict())
    run_wall = None
    try:
        robot = _Robot(scenario)
        closed_loop = scenario.Build(robot)
        budget = task.budget
        result = scenario.RunClosedLoop(
            closed_loop, max_derivative_evaluations=budget.max_derivative_evaluations,
            max_wall_time=budget.max_wall_time)
        run_wall = float(result.stats["wall_time"])
        metrics, failed = SummarizeResult(scenario, closed_loop, result, task.criteria)
        if "model_error_bound" in task.metrics:
            metrics.update(ModelErrorBound(scenario, closed_loop, result,
                                           _SettleFrom(result.times, task.criteria)))
    except Exception as err:  # noqa: BLE001 - every failure of a run is recorded
        kind = _Classify(err)
        record["failure"] = _Failure(kind, err)
        if kind == "exception":
            record["failure"]["traceback"] = traceback.format_exc(limit=-3)
        record["timing"] = _Timing(start)
        return record
    if (metrics["peak_position_error"] > DIVERGENCE_POSITION_ERROR
            or metrics["peak_angle_error"] > _DIVERGENCE_ANGLE_ERROR):
        record.update(metrics)
        record["failure"] = {
            "kind": "divergence", "type": "Divergence",
            "message": f"the posture error grew to {metrics['peak_position_error']:.3g} m / "
                       f"{metrics['peak_angle_error']:.3g} rad, beyond the divergence bound "
                       f"{DIVERGENCE_POSITION_ERROR:g} m / {_DIVERGENCE_ANGLE_ERROR:.3g} rad"}
        record["timing"] = _Timing(start, simulation_wall_time=run_wall)
        return record
    record.update(metrics)
    record["status"] = "ok"
    record["failed_criteria"] = failed
    record["success"] = not failed
    record["timing"] = _Timing(start, simulation_wall_time=run_wall)
    return record
