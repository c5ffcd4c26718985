"""The closed loop of the paper's Section 4: plant (eq. 8) + task-space controller (eqs. 9-11) +
desired posture, built in ONE place, and its simulation with logs as numpy arrays.

.. code-block:: text

    DesiredPostureSource ──r_d, rdot_d, rddot_d──▶ TaskSpaceController ──tau──▶ Plant
            ▲                                             ▲                      │
            │                                             └──── plant_state ─────┘
         trajectory

:func:`BuildClosedLoop` returns a :class:`ClosedLoop` of named handles; :func:`Simulate` runs
Drake's ``Simulator`` on it and returns a :class:`SimulationResult` (arrays, one row per logged
sample, and the integrator's statistics) that can be saved as ``.npz`` or ``.csv``.

Units are SI (m, rad, s, N, N m).
"""

from __future__ import annotations

import csv
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pydrake.systems.analysis import (
    GetIntegrationSchemes,
    ResetIntegratorFromFlags,
    Simulator,
)
from pydrake.systems.framework import DiagramBuilder, EventStatus
from pydrake.systems.primitives import LogVectorOutput

from mm_drake.control.qp import DEFAULT_CONTROL_PERIOD, QpOptions
from mm_drake.control.task_space import LawOptions
from mm_drake.dynamics.reduced import ReducedDynamics
from mm_drake.kinematics.units import SignalUnits
from mm_drake.robots.limits import (
    CheckLimitMode,
    Enforce,
    GravityProblems,
    LimitReport,
    ReportLimits,
    StartProblems,
)
from mm_drake.robots.robot import Robot
from mm_drake.systems.controller import TaskSpaceController
from mm_drake.systems.desired import DesiredPostureSource
from mm_drake.systems.plant import MobileManipulatorPlant
from mm_drake.validation import FiniteVector, Positive

if TYPE_CHECKING:
    import numpy.typing as npt
    from pydrake.systems.framework import Context
    from pydrake.trajectories import Trajectory

    from mm_drake.kinematics.model import MobileManipulatorModel

__all__ = [
    "CONTROLLERS",
    "CheckControllerOptions",
    "DEFAULT_LOG_PERIOD",
    "DEFAULT_MAX_STEP",
    "ClosedLoop",
    "SimulationResult",
    "SimulationBudgetError",
    "BuildClosedLoop",
    "CollectResult",
    "RunStart",
    "Simulate",
    "StartRun",
]

#: Logging period [s] (100 Hz: resolves the closed loop's fastest designed mode, ~2 rad/s in the
#: paper example, with > 300 samples per period).
DEFAULT_LOG_PERIOD = 0.01
#: Largest integration step [s] when ``max_step`` is not given (error-controlled integrators
#: normally take smaller steps; this only stops one from stepping over the whole log period).
DEFAULT_MAX_STEP = 0.1

# Loggers: name -> (system attribute, port name). Only the state and the desired posture are
# logged: every other signal is a function of them, computed after the run by the systems' own
# (generated) functions at the logged samples — the same numbers the ports give, for a fraction
# of the cost of eleven loggers publishing at every sample (ClosedLoop.CalcSignals).
_LOGGED_PORTS = (
    ("state", "plant", "state"),
    ("desired", "source", "desired"),
)


# Drake's schemes without an error estimate: they step at max_step.
_FIXED_STEP_SCHEMES = frozenset({"explicit_euler", "runge_kutta2", "semi_explicit_euler"})


@dataclass
class ClosedLoop:
    """Named handles of the closed-loop diagram built by :func:`BuildClosedLoop`."""

    diagram: object
    plant: object
    controller: object
    source: object
    loggers: dict
    robot: Robot
    trajectory: object
    plant_dynamics: ReducedDynamics
    controller_dynamics: ReducedDynamics
    log_period: float | None  # None: no loggers (``loggers`` is empty)
    #: ``"analytic"`` or ``"qp"``.
    controller_kind: str = "analytic"
    #: The period [s] of a sampled controller (None: the continuous analytic law).
    control_period: float | None = None
    #: The scene the controller keeps its distance from (None: none).
    scene: object = None

    @property
    def model(self) -> MobileManipulatorModel:
        """The robot's kinematic model."""
        return self.robot.model

    def CalcSignals(self, X: npt.ArrayLike, desired: npt.ArrayLike,
                    times: npt.ArrayLike | None = None, records: dict | None = None) -> dict:
        """Every signal of the loop at N samples of its state and desired posture: ``X``
        (N, n + m) rows [q; η], ``desired`` (N, 3p) rows [r_d; ṙ_d; r̈_d]. Returns arrays
        (N rows) ``tau``, ``posture_error``, ``posture_error_rate``, ``manipulability`` (N,),
        ``lambda``, ``r``, ``rdot`` and, for a controller with actuator limits,
        ``limit_scale`` (N,): what the controller's and the plant's output ports give at those
        samples (the same generated arithmetic, in one function per sample).

        For a sampled controller (``control_period`` set) τ is not a function of the sample:
        it is the one held since the last update, read from the controller's ``records``
        (:func:`~mm_drake.systems.sampled.ReadRecords`) at the sample ``times``; the other
        signals come from the law's errors and the plant's λ at that τ."""
        if self.control_period is not None:
            return self._SampledSignals(X, desired, times, records)
        model = self.model
        n, m, p, k = (model.num_positions(), model.num_actuators(),
                      model.num_task_coordinates(), model.num_constraints())
        fn = _GenerateSignals(self.controller.law, self.controller_dynamics, self.plant_dynamics,
                              self.controller.actuator_limits)
        ws_c = self.controller_dynamics.CreateWorkspace()
        ws_p = self.plant_dynamics.CreateWorkspace()
        X = np.asarray(X, dtype=float).tolist()
        desired = np.asarray(desired, dtype=float).tolist()
        rows = [fn(ws_c, ws_p, x[:n], x[n:], d[:p], d[p:2 * p], d[2 * p:])
                for x, d in zip(X, desired)]
        count = len(rows)

        def Column(index, width):
            return np.array([row[index] for row in rows], dtype=float).reshape(count, width)

        signals = {"tau": Column(0, m), "posture_error": Column(1, p),
                   "posture_error_rate": Column(2, p), "manipulability": Column(3, 1)[:, 0],
                   "lambda": Column(4, k), "r": Column(5, p), "rdot": Column(6, p)}
        if self.controller.actuator_limits is not None:
            signals["limit_scale"] = Column(7, 1)[:, 0]
        return signals

    def _SampledSignals(self, X, desired, times, records):
        from mm_drake.systems.controller import TaskErrorsFunction

        if times is None or records is None:
            raise ValueError("a sampled controller's signals need the sample times and the "
                             "controller's records (Simulate passes them)")
        model = self.model
        n, p = model.num_positions(), model.num_task_coordinates()
        X = np.asarray(X, dtype=float)
        desired = np.asarray(desired, dtype=float)
        index = HeldRecordIndex(records["t"], times, self.control_period)
        tau = records["tau"][index]
        errors = TaskErrorsFunction(self.controller.law)
        lam_fn = self.plant_dynamics.ConstraintForceFunction()
        kin = model.PlantOutputsFunction()
        ws_p = self.plant_dynamics.CreateWorkspace()
        err, rate, w, lam, r, rdot = [], [], [], [], [], []
        for x, d, t in zip(X.tolist(), desired.tolist(), tau.tolist()):
            q, eta = x[:n], x[n:]
            e, ed, wi = errors(q, eta, d[:p], d[p:2 * p])
            err.append(e)
            rate.append(ed)
            w.append(wi)
            lam.append(lam_fn(ws_p, q, eta, t))
            _, ri, rdi = kin(q, eta)
            r.append(ri)
            rdot.append(rdi)
        count = len(X)
        k = model.num_constraints()
        signals = {"tau": tau, "posture_error": np.array(err, dtype=float).reshape(count, p),
                   "posture_error_rate": np.array(rate, dtype=float).reshape(count, p),
                   "manipulability": np.array(w, dtype=float).reshape(count),
                   "lambda": np.array(lam, dtype=float).reshape(count, k),
                   "r": np.array(r, dtype=float).reshape(count, p),
                   "rdot": np.array(rdot, dtype=float).reshape(count, p)}
        if "limit_scale" in records and getattr(self.controller, "actuator_limits",
                                                None) is not None:
            signals["limit_scale"] = records["limit_scale"][index][:, 0]
        return signals


def HeldRecordIndex(record_times: npt.ArrayLike, times: npt.ArrayLike,
                    period: float) -> np.ndarray:
    """For each sample time, the index of the control step whose τ is held then (the last
    update at or before it, within 10⁻⁹ of a period's rounding)."""
    record_times = np.asarray(record_times, dtype=float)
    times = np.asarray(times, dtype=float)
    index = np.searchsorted(record_times, times + 1e-9 * period, side="right") - 1
    if len(index) and (index.min() < 0):
        raise ValueError(f"a sample at t = {times[index < 0][0]!r} s precedes the controller's "
                         "first update")
    return index


def _GenerateSignals(law, controller_dynamics, plant_dynamics, limits=None):
    """The float function of every logged signal at one sample, traced from the controller's
    and the plant's own implementations (TaskSpaceControl, ConstraintForce, the model's r, ṙ):
    ``f(ws_controller, ws_plant, q, eta, r_d, rdot_d, rddot_d) -> (τ, r̃, r̃̇, w, λ, r, ṙ,
    s)``, s the actuator-limit scale; the law's parameters are its bound vector
    ``law_params`` (``mm_drake.codegen.Generated``: one code per structure, every gain set)."""
    from mm_drake.codegen import Generated
    from mm_drake.dynamics.reduced import ConstraintForce
    from mm_drake.kinematics.algebra import Dot
    from mm_drake.kinematics.scalar import TRACE
    from mm_drake.systems.controller import TaskSpaceControl

    model = plant_dynamics.model  # (the law may run on a ControlModel of it)
    n, m, p = model.num_positions(), model.num_actuators(), model.num_task_coordinates()

    def Implementation(tape, ws_c, ws_p, q, eta, r_d, rdot_d, rddot_d, traced_law):
        tau, e, ed, w, _, _, scale = TaskSpaceControl(traced_law, controller_dynamics, ws_c, q,
                                                      eta, r_d, rdot_d, rddot_d, TRACE, limits)
        lam = ConstraintForce(model, plant_dynamics.multibody_dynamics, plant_dynamics.E,
                              ws_p, q, eta, tau, TRACE)
        r, B, _ = model.TaskTerms(q, eta, TRACE)
        return [tau, e, ed, w, lam, r, [Dot(row, eta) for row in B], scale]

    return Generated(model, "closed_loop_signals", Implementation,
                     {"ws_c": None, "ws_p": None, "q": n, "eta": m, "r_d": p, "rdot_d": p,
                      "rddot_d": p},
                     given=(controller_dynamics, plant_dynamics, limits),
                     parametrized={"law_params": law},
                     doc=f"the logged signals of {model.name}'s closed loop, generated from "
                         "TaskSpaceControl, ConstraintForce and the model's task terms")


def BuildClosedLoop(robot: Robot, trajectory: Trajectory, Kp: npt.ArrayLike, Kd: npt.ArrayLike, *,
                    plant_dynamics: ReducedDynamics | None = None,
                    controller_dynamics: ReducedDynamics | None = None,
                    law_options: LawOptions | None = None,
                    log_period: float | None = DEFAULT_LOG_PERIOD, desired_input: str = "separate",
                    controller: str = "analytic", control_period: float | None = None,
                    qp: QpOptions | None = None, scene: object = None,
                    **controller_options) -> ClosedLoop:
    """Builds plant + controller + desired-posture source and loggers of every signal.

    Args:
        robot: the ``Robot`` (e.g. ``mm_drake.robots.PioneerCyton5Dof()``).
        trajectory: the desired posture r_d(t) (p × 1 Drake ``Trajectory``, p the robot's task
            size), e.g. an ``mm_drake.trajectories.Circle``.
        Kp, Kd: the gains of eq. 10 (see ``TaskSpaceController``).
        plant_dynamics: the plant's ``ReducedDynamics`` (default ``robot.MakeDynamics()``; e.g.
            ``robot.MakeDynamics(input_matrix=E)``).
        controller_dynamics: the controller's own ``ReducedDynamics`` (default: the plant's, a
            perfect model). Pass ``robot.MakeDynamics(mass_scale=1.2)`` for a model-error
            study.
        law_options: the law's ``mm_drake.control.task_space.LawOptions`` (default
            ``LawOptions()``: the null-space term ``"manipulability"``; ``"joint_limits"``
            keeps the joints inside the robot's limits); its fields given as keywords
            (``null_space="damping"``) replace some of them.
        log_period: the loggers' period [s] > 0, or None for no loggers at all (then
            :func:`Simulate` reports the final sample only: the closed loop's dynamics alone, as
            ``benchmarks/bench_closed_loop.py`` measures them; even loggers that never sample
            cost a little per derivative evaluation, their events being scheduled at every step).
        desired_input: ``"separate"`` (default: the source's r_d, rdot_d, rddot_d ports feed
            the controller's) or ``"stacked"`` (its ``desired`` port feeds the controller's
            single ``desired`` input: two port reads and two source callbacks fewer per
            evaluation, ``mm_drake.systems.controller.DESIRED_INPUTS``; what that saves is
            ``benchmarks/bench_closed_loop.py``'s to say).
        controller: ``"analytic"`` (default: eqs. 9-11, ``TaskSpaceController``; with
            ``control_period``, sampled at that period: ``SampledTaskSpaceController``) or
            ``"qp"`` (the whole-body QP, ``QpTaskSpaceController``: eqs. 9-11 as the closest
            command that keeps the robot's limits, at the period of ``qp``).
        control_period: the period [s] of a sampled controller (the QP's default is
            ``qp.period``, 1 ms; for ``"analytic"``, None is the continuous law).
        qp: the QP's ``mm_drake.control.qp.QpOptions`` (default ``QpOptions()``; only with
            ``controller="qp"``).
        scene: a ``mm_drake.scene.Scene`` whose obstacles the QP keeps its distance from
            (only with ``controller="qp"``).
        controller_options: passed on to the controller: the fields of ``LawOptions``
            (``null_space``, ``null_space_damping``, ``limit_gain``, ...), ``actuator_limits``;
            for the QP also ``distance_query``, ``normal_loads``.

    Loggers (``loggers`` dict keys): ``state`` ([q; η], the plant's) and ``desired``
    ([r_d; ṙ_d; r̈_d], the source's), and for a sampled controller ``record`` (its record at
    every control step, logged at the control period). :func:`Simulate` computes every other
    signal (τ, the errors, w, λ, r, ṙ) at the logged samples with
    :meth:`ClosedLoop.CalcSignals`: the values the systems' ports give there.

    Raises:
        ValueError: the trajectory's size is not the model's p, a trajectory without angular
            rates for the task ``"pose_so3"`` (it needs a ``PoseTrajectory``, a ``Constant`` or a
            ``reference_filter.FilteredTargets`` with its rotation rows),
            a bad log period, or any error of the systems' constructors (gains, options).
    """
    if not isinstance(robot, Robot):
        raise ValueError(
            f"robot must be an mm_drake Robot (e.g. mm_drake.robots.PioneerCyton5Dof()); got "
            f"{type(robot).__name__}")
    model = robot.model
    if log_period is not None:
        log_period = Positive("log_period", log_period, "s")
    p = model.num_task_coordinates()
    rows = getattr(trajectory, "rows", None)
    if rows is None:
        raise ValueError(
            f"trajectory must be a pydrake Trajectory; got {type(trajectory).__name__}"
        )
    if trajectory.rows() != p:
        raise ValueError(
            f"the trajectory has {trajectory.rows()} rows but the model's task posture has p = "
            f"{p} coordinates {list(model.task_coordinate_names())}"
        )
    _CheckRotationRates(trajectory, model)
    if plant_dynamics is None:
        plant_dynamics = robot.MakeDynamics()
    if controller_dynamics is None:
        controller_dynamics = plant_dynamics

    period, sampled = _ControllerChoice(controller, control_period, qp, scene, desired_input)
    CheckControllerOptions("BuildClosedLoop", controller_options, sampled, _OWN_KEYWORDS)
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", MobileManipulatorPlant(robot, plant_dynamics))
    if sampled is None:
        system = TaskSpaceController(robot, Kp, Kd, dynamics=controller_dynamics,
                                     law_options=law_options, desired_input=desired_input,
                                     **controller_options)
    elif sampled == "qp":
        from mm_drake.systems.sampled import QpTaskSpaceController

        options = qp if qp is not None else QpOptions(period=period)
        system = QpTaskSpaceController(robot, Kp, Kd, options=options,
                                       dynamics=controller_dynamics, law_options=law_options,
                                       scene=scene, **controller_options)
    else:
        from mm_drake.systems.sampled import SampledTaskSpaceController

        system = SampledTaskSpaceController(robot, Kp, Kd, dynamics=controller_dynamics,
                                            period=period, law_options=law_options,
                                            **controller_options)
    controller_system = builder.AddNamedSystem("controller", system)
    source = builder.AddNamedSystem("desired_posture", DesiredPostureSource(trajectory))
    builder.Connect(plant.GetOutputPort("state"), controller_system.GetInputPort("plant_state"))
    if desired_input == "stacked" or sampled is not None:
        builder.Connect(source.GetOutputPort("desired"),
                        controller_system.GetInputPort("desired"))
    else:
        for name in ("r_d", "rdot_d", "rddot_d"):
            builder.Connect(source.GetOutputPort(name), controller_system.GetInputPort(name))
    builder.Connect(controller_system.GetOutputPort("tau"), plant.GetInputPort("tau"))
    systems = {"plant": plant, "controller": controller_system, "source": source}
    loggers = {}
    for key, owner, port in _LOGGED_PORTS if log_period is not None else ():
        logger = LogVectorOutput(systems[owner].GetOutputPort(port), builder, log_period)
        logger.set_name(f"log_{key}")
        loggers[key] = logger
    if sampled is not None and log_period is not None:
        logger = LogVectorOutput(controller_system.GetOutputPort("record"), builder,
                                 controller_system.period)
        logger.set_name("log_record")
        loggers["record"] = logger
    diagram = builder.Build()
    diagram.set_name("closed_loop")
    return ClosedLoop(diagram=diagram, plant=plant, controller=controller_system, source=source,
                      loggers=loggers, robot=robot, trajectory=trajectory,
                      plant_dynamics=plant_dynamics, controller_dynamics=controller_dynamics,
                      log_period=log_period, controller_kind=controller,
                      control_period=None if sampled is None else controller_system.period,
                      scene=scene)


#: The controllers ``BuildClosedLoop`` builds.
CONTROLLERS = ("analytic", "qp")
#: BuildClosedLoop's own keywords (for the message about a misspelt one).
_OWN_KEYWORDS = ("plant_dynamics", "controller_dynamics", "law_options", "log_period",
                 "desired_input", "controller", "control_period", "qp", "scene")


def CheckControllerOptions(owner: str, options: dict, sampled: str | None,
                           own: tuple = ()) -> None:
    """Refuses a keyword the controller (``sampled``: None for the continuous analytic law,
    ``"sampled"`` or ``"qp"``) does not take, naming the close valid ones (a misspelt
    ``null_spcae=`` or ``log_perod=``) and ``owner``'s ``own`` keywords among the valid,
    before anything is built (``UnknownArgumentError``)."""
    from mm_drake.validation import CheckKeywords

    valid = set(LawOptions.Names()) | {"actuator_limits"}
    if sampled == "qp":
        valid |= {"distance_query", "normal_loads"}
    CheckKeywords(owner, options, sorted(valid | set(own)))


def _ControllerChoice(controller, control_period, qp, scene, desired_input):
    """(period, None | "sampled" | "qp"): which controller system, at which period."""
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {list(CONTROLLERS)}; got {controller!r}")
    if control_period is not None:
        control_period = Positive("control_period", control_period, "s")
    if controller == "analytic":
        if qp is not None or scene is not None:
            raise ValueError("qp options and a scene are for controller='qp' (the analytic law "
                             "keeps no constraint); pass controller='qp'")
        if control_period is None:
            return None, None
        return control_period, "sampled"
    if qp is not None:
        if not isinstance(qp, QpOptions):
            raise ValueError(f"qp must be mm_drake.control.qp.QpOptions; got {qp!r}")
        if control_period is not None and control_period != qp.period:
            raise ValueError(f"control_period {control_period!r} s differs from the QP "
                             f"options' period {qp.period!r} s; give one of them")
        return qp.period, "qp"
    return (DEFAULT_CONTROL_PERIOD if control_period is None else control_period), "qp"


def _CheckRotationRates(trajectory, model):
    """A task with rotation rows (``"pose_so3"``) reads ω_d and ω̇_d in the trajectory's rate
    rows: only a PoseTrajectory gives them (or a Constant, whose rates are zero, or a
    FilteredTargets that filters those rows on SO(3))."""
    from mm_drake.reference_filter import FilteredTargets
    from mm_drake.trajectories import Constant, PoseTrajectory

    if isinstance(trajectory, FilteredTargets):
        if tuple(trajectory.rotation_rows) != tuple(model.task.rotation_rows):
            raise ValueError(
                f"the task {model.task.name!r} has the rotation rows "
                f"{list(model.task.rotation_rows)} but {trajectory!r} filters the rows "
                f"{list(trajectory.rotation_rows)} on SO(3); build it with rotation_rows="
                f"{list(model.task.rotation_rows)}")
        return
    if not model.task.rotation_rows or isinstance(trajectory, (PoseTrajectory, Constant)):
        return
    raise ValueError(
        f"the task {model.task.name!r} reads the desired angular velocity and acceleration "
        f"(ω_d, ω̇_d) in the rate rows {list(model.task.rotation_rows)} of the trajectory, but "
        f"{trajectory!r} gives the time derivatives of its rows there; use a "
        "mm_drake.trajectories.PoseTrajectory (PoseCircle, PosePointToPoint) or a Constant")


@dataclass
class SimulationResult:
    """Logs of one closed-loop simulation, one row per logged sample (times ascending; for a
    closed loop built with ``log_period=None``, one row: the final time).

    Arrays: ``times`` (N,), ``q`` (N, n), ``eta`` (N, m), ``r``, ``rdot``, ``r_d``, ``rdot_d``,
    ``rddot_d``, ``posture_error`` (the task error e: r̃, angles wrapped; for ``"pose_so3"``
    (p_d − p_WE, Log(R_d R_WEᵀ))), ``posture_error_rate`` (ė, N × p),
    ``tau`` (N, m), ``lambda_`` (N, k; the constraint force λ, N), ``manipulability`` (N,),
    and, for a controller with actuator limits, ``limit_scale`` (N,; the scale s of
    ``mm_drake.control.limits``, 1 where no limit is active; None otherwise); for a robot with
    a support polygon (``mm_drake.robots.support``), ``support_margin`` (N,; m: the centre of
    mass's signed distance from the polygon's boundary, > 0 inside) and, from 3 samples on,
    ``zmp_margin`` (N,; m: the zero-moment point's); None otherwise.
    ``limits``: the run against the limits of the robot's description (a
    ``mm_drake.robots.limits.LimitReport``: which joint left its position limits and when
    first, the largest excess per joint, the same for efforts and speeds, the support margins;
    None only for a result not made by :func:`Simulate`).
    ``stats``: the integrator and its statistics (``steps``, ``derivative_evaluations``,
    ``wall_time`` [s] of ``AdvanceTo``, ``real_time_factor`` = simulated / wall time, step
    sizes, error-control shrinkages) and the settings used. ``names``: the coordinates' names
    per array, and ``"task"``: the task posture's name; ``units``: their SI units
    (``mm_drake.kinematics.units.SignalUnits``), a tuple per vector array, a string for
    ``times`` and ``manipulability``.
    """

    times: np.ndarray
    q: np.ndarray
    eta: np.ndarray
    r: np.ndarray
    rdot: np.ndarray
    r_d: np.ndarray
    rdot_d: np.ndarray
    rddot_d: np.ndarray
    tau: np.ndarray
    lambda_: np.ndarray
    manipulability: np.ndarray
    posture_error: np.ndarray
    posture_error_rate: np.ndarray
    stats: dict = field(default_factory=dict)
    names: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)
    limit_scale: np.ndarray | None = None
    support_margin: np.ndarray | None = None
    zmp_margin: np.ndarray | None = None
    limits: LimitReport | None = None
    #: A sampled controller's records, each control step once (``t`` and the fields of its
    #: ``record_layout``; ``mm_drake.systems.sampled.ReadRecords``); None for the continuous law.
    controller_records: dict | None = None

    _ARRAYS = ("times", "q", "eta", "r", "rdot", "r_d", "rdot_d", "rddot_d", "tau", "lambda_",
               "manipulability", "posture_error", "posture_error_rate")

    def Arrays(self) -> dict:
        """The arrays by name (``lambda`` for ``lambda_``; ``limit_scale`` only for a run with
        actuator limits, ``support_margin`` and ``zmp_margin`` only where computed)."""
        arrays = {("lambda" if k == "lambda_" else k): getattr(self, k) for k in self._ARRAYS}
        for key in ("limit_scale", "support_margin", "zmp_margin"):
            if getattr(self, key) is not None:
                arrays[key] = getattr(self, key)
        return arrays

    def SaveNpz(self, path: str | os.PathLike[str]) -> Path:
        """Writes every array and the stats to a compressed ``.npz`` (``path`` must end in
        ``.npz``, which numpy would otherwise add), readable by ``np.load`` without pickles:
        the stats as strict JSON text in the 0-d string array ``stats``
        (``json.loads(str(np.load(path)["stats"]))``; a value that is None or not finite is
        null) and each stat that is not None as a 0-d array ``stats_<key>``; the names and
        units as ``names_<key>``, ``units_<key>``; the limit report as strict JSON text in
        ``limits``. Returns the path.

        Raises:
            ValueError: another ending, or a path that cannot be written (a folder, an
                unwritable place: the message names the path).
        """
        from mm_drake.files import JsonText, OutputPath

        path = Path(path).expanduser()
        if path.suffix.lower() != ".npz" and not path.is_dir():  # a folder: OutputPath says so
            raise ValueError(f"SaveNpz: {path}: expected a file name ending in .npz; got the "
                             f"ending {path.suffix!r}")
        path = OutputPath(path, "npz file")
        data = dict(self.Arrays())
        if self.limits is not None:
            data["limits"] = np.asarray(JsonText(self.limits.AsDict()))
        data["stats"] = np.asarray(JsonText(self.stats))
        for prefix, values in (("stats", self.stats), ("names", self.names),
                               ("units", self.units)):
            for key, value in values.items():
                if value is None:
                    continue
                array = np.asarray(value)
                if array.dtype.kind != "O":  # np.load reads no object arrays without pickles
                    data[f"{prefix}_{key}"] = array
        try:
            with path.open("wb") as f:
                np.savez_compressed(f, **data)
        except OSError as err:
            raise ValueError(f"npz file {path}: cannot be written: "
                             f"{err.strerror or type(err).__name__}") from None
        return path

    def SaveCsv(self, path: str | os.PathLike[str]) -> Path:
        """Writes one row per sample: ``t`` then every signal's coordinates, with a header of
        column names and units (``t [s]``, ``q_x [m]``, ``q_phi [rad]``, ``eta_v [m/s]``,
        ``tau_v [N]``, ``lambda_lateral [N]``, ``posture_error_phi_E [rad]``,
        ``manipulability [m]``; the units from ``units``, ``[?]`` where a result carries
        none); returns the path.

        Raises:
            ValueError: a path that cannot be written (a folder, a parent that is a file, an
                unwritable place: the message names the path).
        """
        from mm_drake.files import OutputPath

        path = OutputPath(path, "CSV file")

        def Header(name, unit):
            return f"{name} [{unit if unit else '?'}]"

        columns = [(Header("t", self.units.get("times", "s")), self.times)]
        for key, array in self.Arrays().items():
            if key == "times":
                continue
            array = np.asarray(array)
            units = self.units.get(key)
            if array.ndim == 1:
                columns.append((Header(key, units), array))
                continue
            labels = self.names.get(key) or [str(i) for i in range(array.shape[1])]
            units = units or [None] * array.shape[1]
            for j in range(array.shape[1]):
                columns.append((Header(f"{key}_{labels[j]}", units[j]), array[:, j]))
        try:
            with path.open("w", newline="") as f:
                writer = csv.writer(f)
                writer.writerow([name for name, _ in columns])
                for i in range(len(self.times)):
                    writer.writerow([f"{col[i]:.17g}" for _, col in columns])
        except OSError as err:
            raise ValueError(f"CSV file {path}: cannot be written: "
                             f"{err.strerror or type(err).__name__}") from None
        return path


def _Records(closed_loop, data, context):
    """The sampled controller's logged records as arrays (each control step once), with the
    one made at the final time (an update at the run's end time happens after the last log)."""
    from mm_drake.systems.sampled import ReadRecords

    controller = closed_loop.controller
    final = controller.GetOutputPort("record").Eval(controller.GetMyContextFromRoot(context))
    data = np.vstack([np.atleast_2d(data), np.asarray(final).reshape(1, -1)])
    return ReadRecords(controller.record_layout, data)


#: Drake's "first same as last" schemes that, in Drake 1.51, restore the state after a rejected
#: step without invalidating the cached values computed from it: the first derivative
#: evaluation after each rejection then reads the REJECTED step's state through every output
#: port (the plant's state as the controller sees it), though the context holds the restored
#: one. Measured on a two-system feedback loop: exactly one stale evaluation per rejection, for
#: these two schemes only (runge_kutta2/3, radau3, implicit_euler, velocity_implicit_euler and
#: semi_explicit_euler are not affected). See tests/test_controller_and_closed_loop.py.
STALE_CACHE_SCHEMES = frozenset({"runge_kutta5", "bogacki_shampine3"})


def GuardAgainstStaleCaches(context: Context, integrator: str) -> bool:
    """Disables caching in ``context`` when ``integrator`` is one of
    :data:`STALE_CACHE_SCHEMES` (correct results at the cost of recomputing every port value
    each time it is read); returns whether it did."""
    if integrator in STALE_CACHE_SCHEMES:
        context.DisableCaching()
        return True
    return False


class SimulationBudgetError(RuntimeError):
    """:func:`Simulate` stopped because the run used more than its budget of derivative
    evaluations or wall-clock time. Attributes: ``time`` [s] reached, ``duration`` [s] asked
    for, ``derivative_evaluations`` and ``wall_time`` [s] used, ``budget`` (the keyword and its
    value, e.g. ``("max_derivative_evaluations", 500000)``)."""

    def __init__(self, message: str, *, time: float, duration: float,
                 derivative_evaluations: int, wall_time: float,
                 budget: tuple[str, float]) -> None:
        super().__init__(message)
        self.time = time
        self.duration = duration
        self.derivative_evaluations = derivative_evaluations
        self.wall_time = wall_time
        self.budget = budget


def _Budget(name, value, kind):
    if value is None:
        return None
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be None or an integer >= 1; got {value!r}")
        return int(value)
    return Positive(name, value, "s of wall-clock time")


def Simulate(closed_loop: ClosedLoop, duration: float, *, q0: npt.ArrayLike,
             eta0: npt.ArrayLike | None = None, integrator: str = "runge_kutta3",
             accuracy: float = 1e-6, max_step: float | None = None,
             progress: Callable[[float, float], object] | None = None,
             max_derivative_evaluations: int | None = None,
             max_wall_time: float | None = None, limits: str = "default") -> SimulationResult:
    """Simulates the closed loop from t = 0 to ``duration`` with Drake's ``Simulator``.

    Args:
        closed_loop: from :func:`BuildClosedLoop` (each call makes a new Simulator and context,
            so one closed loop can be simulated many times).
        duration: simulated time [s], finite and > 0. The desired trajectory must cover
            [0, duration] (or hold its end values): checked before simulating.
        q0: initial q (n,). eta0: initial η (m,), default zeros.
        integrator: a name from Drake's ``GetIntegrationSchemes()`` (``"runge_kutta3"``,
            ``"runge_kutta5"``, ``"radau3"``, ``"bogacki_shampine3"``, ...).
        accuracy: the integrator's target accuracy (error-controlled schemes; ignored by
            fixed-step ones, which then step at ``max_step``).
        max_step: largest step [s] (default :data:`DEFAULT_MAX_STEP`; the step of a fixed-step
            scheme).
        progress: optional ``callback(t, duration)`` called after every integration step.
        max_derivative_evaluations: None (no limit) or the most derivative evaluations the run
            may use: after the first step that goes over it the run stops with
            :class:`SimulationBudgetError`. A stiff closed loop (large gains) needs many
            more steps than its duration suggests; this keeps such a run from going on unseen.
        max_wall_time: None (no limit) or the most wall-clock seconds ``AdvanceTo`` may take,
            checked after every step in the same way.
        limits: what is done about the limits of the robot's description
            (``mm_drake.robots.limits``): ``"default"`` refuses a start outside them and warns
            after a run that crossed them; ``"error"`` refuses both (the run's crossings raise
            after it, the result attached); ``"warn"`` warns about both; ``"ignore"`` says
            nothing. The result's ``limits`` report is made whatever the mode.

    Both budgets are checked by the Simulator's monitor, once per step (with no budget and no
    ``progress`` there is no monitor at all).

    Limits. The ideal plant has no joint-limit forces and the controller cannot keep a limit,
    so they are checked around the run, independently of the controller:

    - before it: q0 against ``robot.position_limits()`` (not the base's planar pose x, y, φ),
      each joint the robot holds fixed (locked, or welded off the chain) against its own, and,
      for a controller with actuator limits, the effort that holds q0 against gravity against
      the controller's effort limits (a joint that gravity alone pushes past its limit gives way
      from t = 0: a warning, or with ``limits="error"`` a refusal, before anything runs);
    - after it, from the logged samples (q, η, τ as ``ClosedLoop.CalcSignals`` gives them):
      the first logged time and the coordinate that left its position limits, its largest
      excess, the same for |η| beyond the velocity limits and |τ| (less a declared passive
      gravity compensation, ``Robot.gravity_compensated_joints``) beyond the effort limits of
      ``robot.ActuatorLimits()``, and the support margins (``support_margin``, ``zmp_margin``)
      where the robot has a support polygon. A crossing is known only at the logged samples:
      its first time is the first sample outside (the crossing happened within one log period
      before it).

    ``limits="error"`` raises after the run, not at the first crossing: the check reads the
    logged samples, not the integrator's steps, so it costs the run nothing and sees the
    controller from outside; the error carries the whole report (every joint, the largest
    excesses) and the result, to look at what happened.

    Raises:
        ValueError: a bad duration, initial state, integrator name or accuracy; a trajectory
            that ends before ``duration`` or starts after 0; and, during the run, a NaN/inf
            signal or a time outside the trajectory (the message names the port and time).
        SimulationBudgetError: a budget was used up (the message says how far the run got,
            what it used and how to raise the budget).
        mm_drake.robots.limits.LimitError: (a ValueError) a limit of the robot's description
            refused: a start outside them (modes ``"default"`` and ``"error"``), gravity beyond
            the controller's effort limits at the start, or a crossing during the run (mode
            ``"error"``; ``err.result`` and ``err.report`` hold the run).

    Warns:
        mm_drake.robots.limits.LimitWarning: what ``limits`` does not refuse (above).
    """
    duration = Positive("duration", duration, "s")
    run_options = _RunOptions(closed_loop, q0, eta0, integrator, accuracy, max_step)
    if progress is not None and not callable(progress):
        raise ValueError(f"progress must be a callable (t, duration); got {progress!r}")
    max_evaluations = _Budget("max_derivative_evaluations", max_derivative_evaluations, int)
    max_wall_time = _Budget("max_wall_time", max_wall_time, float)
    limits = CheckLimitMode(limits, "Simulate")
    trajectory = closed_loop.trajectory
    hold = bool(getattr(trajectory, "hold", False))
    if not hold:
        start, end = trajectory.start_time(), trajectory.end_time()
        if start > 0.0 or end < duration * (1.0 - 1e-12):
            raise ValueError(
                f"the desired trajectory covers [{start!r}, {end!r}] s but the simulation runs "
                f"over [0, {duration!r}] s; make the trajectory longer (duration >= "
                f"{duration!r} s), simulate less, or build it with hold=True to hold its end "
                f"values ({trajectory!r})"
            )

    start = _StartRun(closed_loop, run_options, limits)
    diagram, simulator, ig = closed_loop.diagram, start.simulator, start.integrator
    context = simulator.get_mutable_context()
    # The monitor's view of the run: when AdvanceTo started, and which budget stopped it.
    run = {"start": None, "exceeded": None}
    if progress is not None or max_evaluations is not None or max_wall_time is not None:
        def Monitor(root_context):
            if progress is not None:
                progress(root_context.get_time(), duration)
            if (max_evaluations is not None
                    and ig.get_num_derivative_evaluations() > max_evaluations):
                run["exceeded"] = ("max_derivative_evaluations", max_evaluations)
            elif (max_wall_time is not None and run["start"] is not None
                    and time.perf_counter() - run["start"] > max_wall_time):
                run["exceeded"] = ("max_wall_time", max_wall_time)
            else:
                return EventStatus.Succeeded()
            return EventStatus.ReachedTermination(diagram, f"{run['exceeded'][0]} used up")

        simulator.set_monitor(Monitor)
    start_wall = time.perf_counter()
    simulator.Initialize()
    init_wall = time.perf_counter() - start_wall
    start_wall = run["start"] = time.perf_counter()
    simulator.AdvanceTo(duration)
    wall = time.perf_counter() - start_wall
    if run["exceeded"] is not None:
        name, value = run["exceeded"]
        t, evaluations = context.get_time(), int(ig.get_num_derivative_evaluations())
        used = (f"{evaluations} derivative evaluations" if name == "max_derivative_evaluations"
                else f"{wall:.3g} s of wall-clock time")
        raise SimulationBudgetError(
            f"the simulation stopped at t = {t:.6g} s of {duration:g} s: it used {used}, more "
            f"than its budget {name}={value:g} ({evaluations} derivative evaluations in "
            f"{wall:.3g} s, {ig.get_num_steps_taken()} steps). Large gains make the closed loop "
            f"stiff and an explicit integrator then takes tiny steps; lower the gains, loosen "
            f"the accuracy, simulate less, or raise the budget ({name}=None lifts it)",
            time=t, duration=duration, derivative_evaluations=evaluations, wall_time=wall,
            budget=(name, value))
    return CollectResult(closed_loop, start, duration=duration, wall=wall, init_wall=init_wall)


@dataclass
class RunStart:
    """A closed loop's ``Simulator`` set up for a run (:func:`StartRun`; not initialized): its
    integrator and settings, and the limit problems accepted at the start (``limits`` mode)."""

    simulator: Simulator
    integrator: object
    integrator_name: str
    accuracy: float
    max_step: float
    limits: str
    accepted: list


def _RunOptions(closed_loop, q0, eta0, integrator, accuracy, max_step):
    """The start and the integrator's settings, checked: (q0, eta0, integrator, accuracy,
    max_step)."""
    model = closed_loop.model
    n, m = model.num_positions(), model.num_actuators()
    q0 = FiniteVector("q0", q0, n, model.position_names())
    eta0 = (np.zeros(m) if eta0 is None else
            FiniteVector("eta0", eta0, m, model.actuator_velocity_names()))
    schemes = GetIntegrationSchemes()
    if integrator not in schemes:
        raise ValueError(f"unknown integrator {integrator!r}; Drake's schemes are {schemes}")
    accuracy = Positive("accuracy", accuracy, "the integrator's relative accuracy")
    max_step = DEFAULT_MAX_STEP if max_step is None else Positive("max_step", max_step, "s")
    return q0, eta0, integrator, accuracy, max_step


def StartRun(closed_loop: ClosedLoop, *, q0: npt.ArrayLike, eta0: npt.ArrayLike | None = None,
             integrator: str = "runge_kutta3", accuracy: float = 1e-6,
             max_step: float | None = None, limits: str = "default") -> RunStart:
    """What :func:`Simulate` does before it runs (the same checks, arguments and limits): a
    ``Simulator`` of ``closed_loop``'s diagram at t = 0 from (q0, eta0), its integrator set up,
    the start checked against the limits of the robot's description. A caller that advances
    the simulator itself (a live session, ``mm_drake.teleop``) calls ``Initialize`` and
    ``AdvanceTo`` and then :func:`CollectResult`; the run is then the one ``Simulate`` makes.

    Raises:
        ValueError, LimitError: as :func:`Simulate`.
    """
    return _StartRun(closed_loop, _RunOptions(closed_loop, q0, eta0, integrator, accuracy,
                                              max_step), CheckLimitMode(limits, "StartRun"))


def _StartRun(closed_loop, options, limits) -> RunStart:
    q0, eta0, integrator, accuracy, max_step = options
    robot = closed_loop.robot
    accepted = StartProblems(robot, q0)
    Enforce(accepted, limits, "start", stacklevel=4)  # the caller of Simulate/StartRun
    controller_limits = getattr(closed_loop.controller, "actuator_limits", None)
    if controller_limits is not None:
        gravity = GravityProblems(robot, q0, controller_limits, closed_loop.plant_dynamics)
        Enforce(gravity, limits, "before_run", stacklevel=4)
        accepted += gravity

    simulator = Simulator(closed_loop.diagram)
    context = simulator.get_mutable_context()
    context.SetTime(0.0)
    plant_context = closed_loop.plant.GetMyMutableContextFromRoot(context)
    plant_context.get_mutable_continuous_state_vector().SetFromVector(
        np.concatenate([q0, eta0]))
    ig = ResetIntegratorFromFlags(simulator, integrator, max_step)
    GuardAgainstStaleCaches(context, integrator)
    if integrator not in _FIXED_STEP_SCHEMES:
        ig.set_target_accuracy(accuracy)
    return RunStart(simulator=simulator, integrator=ig, integrator_name=integrator,
                    accuracy=accuracy, max_step=max_step, limits=limits, accepted=accepted)


def CollectResult(closed_loop: ClosedLoop, start: RunStart, *, duration: float, wall: float,
                  init_wall: float = 0.0) -> SimulationResult:
    """The :class:`SimulationResult` of the run ``start`` (:func:`StartRun`) once its
    simulator has advanced to its end: the logs, every signal at the logged samples
    (``ClosedLoop.CalcSignals``), the statistics (``duration`` [s] simulated, ``wall`` [s] the
    wall-clock time it took, ``init_wall`` [s] the ``Initialize``'s) and the limit report,
    enforced in the run's ``limits`` mode (as :func:`Simulate` does after its run)."""
    model = closed_loop.model
    n = model.num_positions()
    context = start.simulator.get_mutable_context()
    ig, integrator, accuracy = start.integrator, start.integrator_name, start.accuracy
    max_step, accepted, limits = start.max_step, start.accepted, start.limits
    error_controlled = integrator not in _FIXED_STEP_SCHEMES
    records = None
    if closed_loop.loggers:
        logs = {key: logger.FindLog(context) for key, logger in closed_loop.loggers.items()}
        times = logs["state"].sample_times().copy()
        for key, log in logs.items():
            if key == "record":
                continue  # at the control period
            if log.sample_times().shape != times.shape or np.any(log.sample_times() != times):
                raise RuntimeError(f"logger {key!r} sampled at other times than the state's")
        state = logs["state"].data().T.copy()
        desired = logs["desired"].data().T.copy()
        if "record" in logs:
            records = _Records(closed_loop, logs["record"].data().T, context)
    else:
        # No loggers: one sample, the final time and state.
        times = np.array([context.get_time()])
        systems = {"plant": closed_loop.plant, "source": closed_loop.source}
        final = {key: systems[owner].GetOutputPort(port).Eval(
            systems[owner].GetMyContextFromRoot(context)) for key, owner, port in _LOGGED_PORTS}
        state = np.array(final["state"], dtype=float).reshape(1, -1)
        desired = np.array(final["desired"], dtype=float).reshape(1, -1)
    if closed_loop.control_period is not None and records is None:
        # No loggers: the controller's last record is the one in force at the final time.
        records = _Records(closed_loop, closed_loop.controller.GetOutputPort("record").Eval(
            closed_loop.controller.GetMyContextFromRoot(context)).reshape(1, -1), context)
    start_signals = time.perf_counter()
    signals = closed_loop.CalcSignals(state, desired, times, records)
    signals_wall = time.perf_counter() - start_signals
    p = model.num_task_coordinates()
    signals.update(r_d=desired[:, :p], rdot_d=desired[:, p:2 * p], rddot_d=desired[:, 2 * p:])

    def Rows(key):
        return signals[key]

    stats = {
        "integrator": integrator,
        "error_controlled": bool(error_controlled),
        "accuracy": accuracy if error_controlled else float("nan"),
        "max_step": max_step,
        "duration": duration,
        "steps": int(ig.get_num_steps_taken()),
        "derivative_evaluations": int(ig.get_num_derivative_evaluations()),
        "step_shrinkages_from_error_control": int(
            ig.get_num_step_shrinkages_from_error_control()),
        "largest_step": float(ig.get_largest_step_size_taken()),
        "smallest_adapted_step": float(ig.get_smallest_adapted_step_size_taken()),
        "wall_time": wall,
        "signals_wall_time": signals_wall,
        "initialize_wall_time": init_wall,
        "real_time_factor": duration / wall if wall > 0.0 else float("inf"),
        "log_period": closed_loop.log_period,
    }
    task = list(model.task_coordinate_names())
    names = {"q": list(model.position_names()), "eta": list(model.actuator_velocity_names()),
             "r": task, "rdot": task, "r_d": task, "rdot_d": task, "rddot_d": task,
             "posture_error": task, "posture_error_rate": task,
             "tau": [f"{v}" for v in model.actuator_velocity_names()],
             "lambda": list(model.constraint_names()),
             "task": model.task.name}
    if hasattr(closed_loop.controller, "constraint_names"):
        names["constraints"] = list(closed_loop.controller.constraint_names)  # the QP's
    stats["controller"] = closed_loop.controller_kind
    stats["control_period"] = closed_loop.control_period
    units = SignalUnits(model)
    if "limit_scale" in signals:
        units["limit_scale"] = "-"
        stats["limit_active_fraction"] = float(np.mean(signals["limit_scale"] < 1.0))
        stats["smallest_limit_scale"] = float(np.min(signals["limit_scale"]))
    start_limits = time.perf_counter()
    report = _LimitReport(closed_loop, times, state[:, :n], state[:, n:], signals["tau"],
                          accepted)
    stats["limits_wall_time"] = time.perf_counter() - start_limits
    support = report.support
    if support is not None:
        units["support_margin"] = "m"
        if support.zmp_margin is not None:
            units["zmp_margin"] = "m"
    result = SimulationResult(
        times=times, q=state[:, :n], eta=state[:, n:], r=Rows("r"), rdot=Rows("rdot"),
        r_d=Rows("r_d"), rdot_d=Rows("rdot_d"), rddot_d=Rows("rddot_d"), tau=Rows("tau"),
        lambda_=Rows("lambda"), manipulability=Rows("manipulability"),
        posture_error=Rows("posture_error"), posture_error_rate=Rows("posture_error_rate"),
        stats=stats, names=names, units=units, limit_scale=signals.get("limit_scale"),
        support_margin=None if support is None else support.com_margin,
        zmp_margin=None if support is None else support.zmp_margin, limits=report,
        controller_records=records)
    Enforce(report.Describe(), limits, "run", report=report, result=result, stacklevel=4)
    return result


def _LimitReport(closed_loop, times, q, eta, tau, accepted) -> LimitReport:
    """The run's limit report (``mm_drake.robots.limits.ReportLimits``) with its support
    margins where the robot has a support polygon (else the reason it has none)."""
    from mm_drake.robots.support import CalcSupportMargins, SupportPolygonOf

    robot = closed_loop.robot
    support = note = None
    try:
        SupportPolygonOf(robot)
    except ValueError as err:
        note = str(err)
    else:
        support = CalcSupportMargins(robot, times, q, eta)
    return ReportLimits(robot, times, q, eta, tau, dynamics=closed_loop.plant_dynamics,
                        support=support, support_note=note, start=accepted)
