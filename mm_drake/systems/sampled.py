"""Discrete-time task-space controllers: the robot's control loop at a fixed period h, holding τ
between updates while the plant stays continuous.

- :class:`QpTaskSpaceController`: the whole-body QP (:mod:`mm_drake.control.qp`): eqs. 9-11 as
  the closest command that keeps the efforts, speeds, joint limits, friction budget and
  distances to a scene.
- :class:`SampledTaskSpaceController`: the analytic law of eqs. 9-11 sampled at the same period
  (and, with ``actuator_limits``, scaled into the actuator limits as ``TaskSpaceController``
  does): the like-for-like comparison.

What sampling changes against the continuous ``TaskSpaceController``. The continuous law
evaluates τ at every derivative evaluation, so η̇ = a holds at every instant and eq. 10 holds
exactly (to the integrator's accuracy). A sampled controller computes τ_k at t_k = k h from the
state x(t_k) and holds it until t_{k+1} (a zero-order hold): within a period the state moves
while τ does not, so the task error follows eq. 10 up to an error of order h (for the paper's
gains, ω_n = 2 rad/s, and h = 1 ms, the difference is ~10⁻³ of the error; the tests measure
it). The plant's integrator also restarts at every update (the right-hand side jumps there), so
a run costs at least one integration step per period.

Each update writes a *record* (the system's discrete state, :class:`RecordLayout`): the time and
state it sampled, the τ it chose and what led to it (for the QP: the law's command, the status,
which constraints were active or relaxed, the solver's iterations and time). The ``tau`` output
is the record's τ; the ``record`` output is the whole vector, which ``BuildClosedLoop`` logs at
the period so that every step can be checked after the run (:func:`ReadRecords`).

Both systems are float-only LeafSystems: a QP's solution is a piecewise function of the state
(its active set switches), so there is no AutoDiffXd version; linearize the analytic law
(``TaskSpaceController``) instead, which is the QP's solution where no constraint binds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from pydrake.systems.framework import LeafSystem

from mm_drake.control.qp import (
    DEFAULT_CONTROL_PERIOD,
    STATUS_CODES,
    QpOptions,
    TaskSpaceQp,
)
from mm_drake.control.task_space import SingularityDamping, SingularTaskJacobianError
from mm_drake.dynamics.reduced import NotPositiveDefiniteError, SingularInputMatrixError
from mm_drake.kinematics.scalar import Value
from mm_drake.systems.controller import (
    CheckActuatorLimits,
    MakeTaskSpaceLaw,
    TaskSpaceControlFunction,
)
from mm_drake.systems.workspace import DeclareScratch, DeclareWorkspace
from mm_drake.validation import Positive

if TYPE_CHECKING:
    from collections.abc import Callable

    import numpy.typing as npt
    from pydrake.systems.framework import InputPort

    from mm_drake.control.task_space import TaskSpaceLaw
    from mm_drake.dynamics.limits import ActuatorLimits
    from mm_drake.dynamics.reduced import ReducedDynamics
    from mm_drake.robots.robot import Robot
    from mm_drake.scene import DistanceQuery, Scene

__all__ = [
    "QpTaskSpaceController",
    "RecordLayout",
    "ReadRecords",
    "SampledTaskSpaceController",
]


@dataclass(frozen=True)
class RecordLayout:
    """The entries of a sampled controller's record: name -> (start, size), in order."""

    fields: tuple

    @classmethod
    def Make(cls, sizes: list[tuple[str, int]]) -> RecordLayout:
        out, start = [], 0
        for name, size in sizes:
            out.append((name, start, size))
            start += size
        return cls(tuple(out))

    @property
    def size(self) -> int:
        return sum(size for _, _, size in self.fields)

    def Slice(self, name: str) -> slice:
        for key, start, size in self.fields:
            if key == name:
                return slice(start, start + size)
        raise KeyError(f"no record field {name!r}; the fields are {self.names}")

    @property
    def names(self) -> list[str]:
        return [name for name, _, _ in self.fields]

    def Split(self, data: np.ndarray) -> dict:
        """The fields of records ``data`` (N × size, or size) by name."""
        data = np.asarray(data, dtype=float)
        return {name: data[..., start:start + size] for name, start, size in self.fields}


def ReadRecords(layout: RecordLayout, data: npt.ArrayLike) -> dict:
    """The control steps logged from a sampled controller's ``record`` output (N × size rows,
    as a logger gives them, in time order): each step once (a step is logged again until the
    next update; rows are kept where their sample time ``t`` changes), as arrays by field name,
    ``t`` (N,) first."""
    data = np.atleast_2d(np.asarray(data, dtype=float))
    t = data[:, layout.Slice("t")][:, 0]
    keep = np.ones(len(t), dtype=bool)
    keep[1:] = t[1:] != t[:-1]
    fields = layout.Split(data[keep])
    fields["t"] = fields["t"][:, 0]
    return fields


class _SampledController(LeafSystem):
    """What both sampled controllers share: the ports, the periodic update and the record."""

    def __init__(self, robot: Robot, dynamics: ReducedDynamics, period: float,
                 layout: RecordLayout, name: str, step, hold: bool) -> None:
        LeafSystem.__init__(self)
        model = robot.model
        self._robot, self._model, self._dynamics = robot, model, dynamics
        self._period = Positive("period", period, "s", owner=name)
        n, m, p = model.num_positions(), model.num_actuators(), model.num_task_coordinates()
        self._n, self._m, self._p = n, m, p
        self._layout = layout
        self._state_port = self.DeclareVectorInputPort("plant_state", n + m)
        self._desired_port = self.DeclareVectorInputPort("desired", 3 * p)
        self._workspace = DeclareWorkspace(self, dynamics)
        if layout.fields[0][:2] != ("t", 0) or layout.fields[1][:2] != ("x", 1):
            raise ValueError("a record starts with its fields t and x")
        self._tau_slice = layout.Slice("tau")
        self._x_slice = layout.Slice("x")
        self._slices = {name: slice(start, start + size) for name, start, size in layout.fields}
        self._label = name
        # (context, q, eta, r_d, rdot_d, rddot_d, record) writes the step's fields into record.
        self._step = step
        self._hold = bool(hold)
        if self._hold:
            self._record_index = self.DeclareDiscreteState(layout.size)
            self._record_port = self.DeclareStateOutputPort("record", self._record_index)
            self.DeclareVectorOutputPort("tau", m, self._CalcTau,
                                         prerequisites_of_calc={self.xd_ticket()})
            self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._Update)
            self.DeclareInitializationDiscreteUpdateEvent(self._Update)
        else:
            # For a discrete plant of the same period that holds τ itself (the contact twin):
            # the record is computed from the inputs when the plant's step reads it.
            inputs = {self.input_port_ticket(self._state_port.get_index()),
                      self.input_port_ticket(self._desired_port.get_index())}
            self._record_port = self.DeclareVectorOutputPort(
                "record", layout.size, self._CalcRecord, prerequisites_of_calc=inputs)
            self.DeclareVectorOutputPort("tau", m, self._CalcTauFromRecord,
                                         prerequisites_of_calc=inputs)

    @property
    def robot(self) -> Robot:
        return self._robot

    @property
    def period(self) -> float:
        """The control period h [s]."""
        return self._period

    @property
    def singularity_damping(self) -> SingularityDamping:
        """The law's singularity damping (as ``TaskSpaceController``'s)."""
        return self._law.damping

    @property
    def record_layout(self) -> RecordLayout:
        """The fields of the ``record`` output."""
        return self._layout

    def get_plant_state_input_port(self) -> InputPort:
        return self._state_port

    @property
    def holds(self) -> bool:
        """Whether the system holds τ itself (a periodic update; False: computed from the
        inputs whenever they change, for a discrete plant that holds it)."""
        return self._hold

    def _CalcTau(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._record_index).value()[
            self._tau_slice])

    def _CalcTauFromRecord(self, context, output):
        output.SetFromVector(self._record_port.Eval(context)[self._tau_slice])

    def _CalcRecord(self, context, output):
        output.SetFromVector(self._Record(context))

    def _Read(self, context):
        x = self._state_port.EvalBasicVector(context).value().tolist()
        d = self._desired_port.EvalBasicVector(context).value().tolist()
        if not math.isfinite(sum(x) + sum(d)):  # one sum finds any NaN or inf
            self._RaiseNonFinite(context, x, d)
        n, p = self._n, self._p
        return x, x[:n], x[n:], d[:p], d[p:2 * p], d[2 * p:]

    def _RaiseNonFinite(self, context, x, d):
        for port, values, hint in (
                (self._state_port, x, " (the plant's state: the simulation has diverged or was "
                 "started from a non-finite q0/eta0)"),
                (self._desired_port, d, " (check the desired trajectory feeding it)")):
            bad = [i for i, v in enumerate(values) if not math.isfinite(v)]
            if bad:
                raise ValueError(
                    f"{self._label}: input port '{port.get_name()}' holds non-finite values at "
                    f"t = {context.get_time()!r} s: entries {bad} of {list(values)}{hint}")

    def _Update(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._record_index).SetFromVector(
            self._Record(context))

    def _Record(self, context):
        x, q, eta, r_d, rdot_d, rddot_d = self._Read(context)
        out = np.empty(self._layout.size)
        out[0] = context.get_time()
        out[self._x_slice] = x
        try:
            self._step(context, q, eta, r_d, rdot_d, rddot_d, out)
        except (SingularTaskJacobianError, SingularInputMatrixError,
                NotPositiveDefiniteError) as err:
            raise type(err)(f"{self._label} at t = {context.get_time()!r} s, q = "
                            f"{[Value(v) for v in q]}: {err}") from None
        tau = out[self._tau_slice]
        if not math.isfinite(tau.sum()):
            raise ValueError(f"{self._label}: non-finite tau = {tau.tolist()} at t = "
                             f"{context.get_time()!r} s, q = {q}, eta = {eta}")
        return out


class SampledTaskSpaceController(_SampledController):
    """The analytic law of eqs. 9-11 at a fixed period (see the module docstring).

    .. pydrake_system::

        name: SampledTaskSpaceController
        input_ports:
        - plant_state
        - desired
        output_ports:
        - record
        - tau

    Args:
        robot, Kp, Kd, dynamics, law options (``null_space``, ...), ``actuator_limits``: as
            ``TaskSpaceController``.
        period: the control period h [s] (default 1 ms).
        hold: True (default): the system updates every period and holds τ; False: τ is
            computed from the inputs whenever the diagram reads it, for a discrete plant of
            the same period that holds it (the contact twin).

    Record fields: ``t``, ``x`` ([q; η] sampled), ``tau``, ``a`` (the acceleration τ gives),
    ``limit_scale`` (1: no actuator limit active), ``posture_error``, ``posture_error_rate``,
    ``manipulability``.
    """

    def __init__(self, robot: Robot, Kp: npt.ArrayLike, Kd: npt.ArrayLike, *,
                 dynamics: ReducedDynamics | None = None,
                 period: float = DEFAULT_CONTROL_PERIOD,
                 actuator_limits: ActuatorLimits | bool | None = None, hold: bool = True,
                 **law_options) -> None:
        dynamics = _Dynamics(robot, dynamics)
        self._law = MakeTaskSpaceLaw(robot, Kp, Kd, **law_options)
        self._limits = CheckActuatorLimits(robot, actuator_limits)
        self._control_fn = TaskSpaceControlFunction(self._law, dynamics, self._limits)
        model = robot.model
        n, m, p = model.num_positions(), model.num_actuators(), model.num_task_coordinates()
        layout = RecordLayout.Make([("t", 1), ("x", n + m), ("tau", m), ("a", m),
                                    ("limit_scale", 1), ("posture_error", p),
                                    ("posture_error_rate", p), ("manipulability", 1)])
        super().__init__(robot, dynamics, period, layout, "SampledTaskSpaceController",
                         self._Step, hold)

    @property
    def law(self) -> TaskSpaceLaw:
        return self._law

    @property
    def actuator_limits(self) -> ActuatorLimits | None:
        return self._limits

    def _Step(self, context, q, eta, r_d, rdot_d, rddot_d, out):
        ws = self._workspace.Eval(context)
        tau, e, ed, w, _, a, scale = self._control_fn(ws, q, eta, r_d, rdot_d, rddot_d)
        s = self._slices
        out[s["tau"]], out[s["a"]], out[s["limit_scale"]] = tau, a, scale
        out[s["posture_error"]], out[s["posture_error_rate"]] = e, ed
        out[s["manipulability"]] = w


class QpTaskSpaceController(_SampledController):
    """The whole-body task-space QP at a fixed period (:mod:`mm_drake.control.qp`).

    .. pydrake_system::

        name: QpTaskSpaceController
        input_ports:
        - plant_state
        - desired
        output_ports:
        - record
        - tau

    Args:
        robot, Kp, Kd, dynamics, law options (``null_space``, ...): the analytic law the QP
            stays closest to (as ``TaskSpaceController``).
        options: :class:`~mm_drake.control.qp.QpOptions` (the period, which constraints, the
            weights, the solver).
        actuator_limits: True (default: the description's efforts and speeds,
            ``robot.ActuatorLimits()``), an ``ActuatorLimits``, or None (none kept).
        position_limits: (lower, upper) of q kept by the joint-limit barrier (default: the
            description's, ``robot.position_limits()``; the base's x, y, φ never).
        scene: a ``mm_drake.scene.Scene`` whose obstacles the robot keeps its distance from
            (None: no distance constraints).
        distance_query: instead of ``scene``, a callable that makes a
            ``mm_drake.scene.DistanceQuery`` (one per Context), e.g. with another collision
            model (``RobotCollisionGeometry(robot, "spheres")``).
        hold: as for ``SampledTaskSpaceController``.

    Record fields: ``t``, ``x``, ``tau``, ``etadot`` (η̇ the command gives), ``tau_law`` (the
    analytic law's τ at the same state and time), ``status`` (0 solved, 1 relaxed, 2 failed:
    :data:`~mm_drake.control.qp.STATUS_CODES`), ``iterations``, ``solve_time`` [s],
    ``posture_error``, ``posture_error_rate``, ``manipulability``, ``active`` and ``slack`` (one
    per constraint of :attr:`constraint_names`), ``distance`` (the constrained pairs' distances,
    closest first; NaN in unused slots).
    """

    def __init__(self, robot: Robot, Kp: npt.ArrayLike, Kd: npt.ArrayLike, *,
                 options: QpOptions | None = None, dynamics: ReducedDynamics | None = None,
                 actuator_limits: ActuatorLimits | bool | None = True,
                 position_limits: tuple | None = None, scene: Scene | None = None,
                 distance_query: Callable[[], DistanceQuery] | None = None,
                 normal_loads: Callable[..., np.ndarray] | None = None, hold: bool = True,
                 **law_options) -> None:
        options = QpOptions() if options is None else options
        if not isinstance(options, QpOptions):
            raise ValueError(f"options must be mm_drake.control.qp.QpOptions; got {options!r}")
        dynamics = _Dynamics(robot, dynamics)
        law = MakeTaskSpaceLaw(robot, Kp, Kd, **law_options)
        limits = CheckActuatorLimits(robot, actuator_limits)
        if position_limits is None:
            position_limits = robot.position_limits()
        if (distance_query is None and options.distances
                and (scene is not None or options.self_collision_pairs)):
            from mm_drake.scene import DistanceQuery, RobotCollisionGeometry, Scene

            scene = Scene(()) if scene is None else scene  # self-collision pairs alone

            collision = RobotCollisionGeometry(robot)

            def distance_query():  # one per Context (a query holds a plant context)
                return DistanceQuery(robot, scene, collision=collision,
                                     self_collision_pairs=options.self_collision_pairs,
                                     influence_distance=options.influence_distance)
        self._scene = scene
        self._qp = TaskSpaceQp(robot, law, dynamics, options, actuator_limits=limits,
                               position_limits=position_limits, distance_query=distance_query,
                               normal_loads=normal_loads)
        self._law, self._limits, self._options = law, limits, options
        model = robot.model
        n, m, p = model.num_positions(), model.num_actuators(), model.num_task_coordinates()
        nc = len(self._qp.constraint_names)
        slots = options.max_distance_pairs if distance_query is not None else 0
        layout = RecordLayout.Make([
            ("t", 1), ("x", n + m), ("tau", m), ("etadot", m), ("tau_law", m), ("status", 1),
            ("iterations", 1), ("solve_time", 1), ("posture_error", p),
            ("posture_error_rate", p), ("manipulability", 1), ("active", nc), ("slack", nc),
            ("distance", slots)])
        super().__init__(robot, dynamics, options.period, layout, "QpTaskSpaceController",
                         self._Step, hold)
        qp = self._qp
        self._qp_workspace = DeclareScratch(self, "QP workspace", qp.CreateWorkspace)

    @property
    def law(self) -> TaskSpaceLaw:
        """The analytic law the QP stays closest to."""
        return self._law

    @property
    def qp(self) -> TaskSpaceQp:
        return self._qp

    @property
    def options(self) -> QpOptions:
        return self._options

    @property
    def actuator_limits(self) -> ActuatorLimits | None:
        return self._limits

    @property
    def scene(self) -> Scene | None:
        return self._scene

    @property
    def constraint_names(self) -> tuple:
        """The names of the ``active`` and ``slack`` record entries (``"effort:<actuator>"``,
        ``"speed:..."``, ``"joint:<coordinate>"``, ``"friction:<face>"``,
        ``"distance:<slot>"``)."""
        return self._qp.constraint_names

    def _Step(self, context, q, eta, r_d, rdot_d, rddot_d, out):
        ws = self._workspace.Eval(context)
        qp_ws = self._qp_workspace.Eval(context)
        step = self._qp.Solve(qp_ws, ws, q, eta, r_d, rdot_d, rddot_d)
        s = self._slices
        out[s["tau"]], out[s["etadot"]], out[s["tau_law"]] = step.tau, step.etadot, step.tau_law
        out[s["status"]] = STATUS_CODES[step.status]
        out[s["iterations"]], out[s["solve_time"]] = step.iterations, step.solve_time
        out[s["posture_error"]] = step.posture_error
        out[s["posture_error_rate"]] = step.posture_error_rate
        out[s["manipulability"]] = step.manipulability
        out[s["active"]], out[s["slack"]] = step.active, step.slack
        distance = out[s["distance"]]
        distance[:] = np.nan
        distance[:len(step.distances)] = step.distances


def _Dynamics(robot, dynamics):
    from mm_drake.dynamics.reduced import ReducedDynamics
    from mm_drake.robots.robot import Robot

    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be an mm_drake Robot; got {type(robot).__name__}")
    if dynamics is None:
        return robot.MakeDynamics()
    if not isinstance(dynamics, ReducedDynamics) or dynamics.model is not robot.model or \
            dynamics.scalar_type is not float:
        raise ValueError("dynamics must be a float ReducedDynamics of the robot's model "
                         "(robot.MakeDynamics(...))")
    return dynamics

