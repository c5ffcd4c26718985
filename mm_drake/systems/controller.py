"""The task-space controller of the paper's Section 4 as a Drake system: eq. 11
(:class:`~mm_drake.control.task_space.TaskSpaceLaw`) then eq. 9
(:func:`~mm_drake.dynamics.reduced.InverseDynamicsTorque`) on the controller's own model of the
robot's dynamics.

- inner loop, inverse dynamics (computed torque, eq. 9): ``τ = (Sᵀ E)⁻¹ (m(q, η) + M(q) a)``
  makes ``η̇ = a`` when the controller's model of M, m and E is the plant's;
- outer loop, resolved acceleration in task space (eq. 11), so that the task error obeys
  eq. 10, ``r̃̈ + K_d r̃̇ + K_p r̃ = 0``, where B has full row rank.

One implementation: for floats the controller runs ONE function generated from the law and
eq. 9 together (:func:`TaskSpaceControl` traced: kinematics, law and the inverse-dynamics call
in one straight-line function); for AutoDiffXd (``Linearize``) it runs
:func:`TaskSpaceControl` itself.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from mm_drake.codegen import Generated
from mm_drake.control.control_model import (
    ControlModel,
    LawAcceleration,
    LawErrors,
)
from mm_drake.control.limits import ClampToVelocityLimits, ScaleToEffortLimits
from mm_drake.control.task_space import (
    LawOptions,
    SingularityDamping,
    SingularTaskJacobianError,
    TaskSpaceLaw,
)
from mm_drake.dynamics.limits import ActuatorLimits
from mm_drake.dynamics.reduced import (
    InverseDynamicsTorque,
    NotPositiveDefiniteError,
    ReducedDynamics,
    SingularInputMatrixError,
)
from mm_drake.kinematics.model import MobileManipulatorModel
from mm_drake.kinematics.scalar import AUTODIFF, FLOAT, SYMBOLIC, TRACE, Select, Value
from mm_drake.robots.robot import Robot
from mm_drake.systems.vectors import VectorsOf
from mm_drake.systems.workspace import DeclareCached, DeclareWorkspace

if TYPE_CHECKING:
    import numpy.typing as npt
    from pydrake.systems.framework import InputPort_, SystemScalarConverter

    from mm_drake.codegen import Param
    from mm_drake.dynamics.multibody import MultibodyWorkspace
    from mm_drake.kinematics.model import MobileManipulatorModel
    from mm_drake.kinematics.scalar import Scalar, ScalarKind

__all__ = [
    "CONTROL_ERRORS",
    "CheckActuatorLimits",
    "ControlModel",
    "LawAcceleration",
    "MakeTaskSpaceLaw",
    "DESIRED_INPUTS",
    "LawErrors",
    "TaskErrorsFunction",
    "TaskSpaceControl",
    "TaskSpaceControlFunction",
    "TaskSpaceController",
    "TaskSpaceController_",
]

#: Layouts of the controller's desired-posture input: three ports "r_d", "rdot_d", "rddot_d"
#: (the default), or one "desired" port [r_d; ṙ_d; r̈_d] (3p) that saves two port reads and two
#: output callbacks of the source per evaluation.
DESIRED_INPUTS = ("separate", "stacked")


def TaskSpaceControl(law: TaskSpaceLaw, dynamics: ReducedDynamics,
                     workspace: MultibodyWorkspace | Param, q: Sequence[Scalar],
                     eta: Sequence[Scalar], r_d: Sequence[Scalar], rdot_d: Sequence[Scalar],
                     rddot_d: Sequence[Scalar], kind: ScalarKind,
                     limits: ActuatorLimits | None = None
                     ) -> tuple[list[Scalar], list[Scalar], list[Scalar], Scalar, Scalar,
                                list[Scalar], Scalar]:
    """The whole control law on scalars of ``kind``: eq. 11 then eq. 9, and, with ``limits``,
    the command held within the actuator limits (:mod:`mm_drake.control.limits`: the actuators
    at their speed limits held back, then the command scaled into the effort limits; a second
    inverse-dynamics call gives τ at a = 0). Returns (τ (m), r̃ (p), r̃̇ (p), w, λ², a (m),
    s): a the acceleration τ produces, s the limit scale (1: no limit active, or no limits).

    A law on a :func:`ControlModel` in other actuator velocities (a wheel-level base's
    (v, φ̇)) gets η in those and returns its acceleration in them; a is converted back."""
    a, e, ed, w, lam2 = LawAcceleration(law, q, eta, r_d, rdot_d, rddot_d, kind)
    if limits is not None:
        a, kept = ClampToVelocityLimits(limits, eta, a)
    tau = InverseDynamicsTorque(dynamics.model, dynamics.multibody_dynamics, dynamics.E,
                                workspace, q, eta, a, kind)
    if limits is None:
        return tau, e, ed, w, lam2, a, 1.0
    tau0 = InverseDynamicsTorque(dynamics.model, dynamics.multibody_dynamics, dynamics.E,
                                 workspace, q, eta, [0.0 * x for x in a], kind)
    tau, a, scale = ScaleToEffortLimits(limits, tau0, tau, a)
    if not (isinstance(kept, float) and kept == 1.0):
        scale = Select(kept < scale, kept, scale)
    return tau, e, ed, w, lam2, a, scale


def MakeTaskSpaceLaw(robot: Robot, Kp: npt.ArrayLike, Kd: npt.ArrayLike,
                     law_options: LawOptions | None = None, **options: object) -> TaskSpaceLaw:
    """The law of eqs. 10-11 a controller of ``robot`` runs (on :func:`ControlModel` of its
    model), with ``law_options`` (a :class:`~mm_drake.control.task_space.LawOptions`, default
    the defaults) and ``options``, its fields as keywords, replacing some of them;
    ``position_limits`` defaults, for ``null_space="joint_limits"``, to the robot's joint limits
    (``robot.position_limits()``, the URDF's) without the base's planar pose x, y, φ;
    ``base_weight`` k weighs the base's actuators k and the others 1 (base motion k times
    dearer than arm motion; ``mm_drake.control.task_space``).

    Raises:
        ValueError: an unknown option (the message lists the valid ones), bad gains or options.
    """
    options = LawOptions.Of(law_options, **options)
    model = robot.model
    if options.null_space == "joint_limits" and options.position_limits is None:
        # The joints' limits: the base's planar pose (x, y, φ) on the floor is no joint.
        lower, upper = robot.position_limits()
        pose = list(model.base.pose_indices())
        lower[pose], upper[pose] = -np.inf, np.inf
        options = replace(options, position_limits=(lower, upper))
    return TaskSpaceLaw(ControlModel(model), Kp, Kd, options)


def CheckActuatorLimits(robot: Robot, actuator_limits: ActuatorLimits | bool | None
                        ) -> ActuatorLimits | None:
    """None, the robot's own limits (True) or the given ActuatorLimits, checked against the
    model's actuators (a controller's ``actuator_limits`` argument)."""
    if actuator_limits is None or actuator_limits is False:
        return None
    if actuator_limits is True:
        actuator_limits = robot.ActuatorLimits()
    if not isinstance(actuator_limits, ActuatorLimits):
        raise ValueError(f"actuator_limits must be None, True (the robot's own, from its "
                         f"description) or an ActuatorLimits; got {actuator_limits!r}")
    names = robot.model.actuator_velocity_names()
    if len(actuator_limits) != len(names):
        raise ValueError(f"actuator_limits has {len(actuator_limits)} actuators "
                         f"{list(actuator_limits.names)}; the model's are {list(names)}")
    return actuator_limits


#: The errors the generated control functions raise (the generic code's, by name).
CONTROL_ERRORS = {cls.__name__: cls for cls in (NotPositiveDefiniteError,
                                                SingularInputMatrixError,
                                                SingularTaskJacobianError)}


def TaskSpaceControlFunction(law: TaskSpaceLaw, dynamics: ReducedDynamics,
                             limits: ActuatorLimits | None = None) -> Callable[..., tuple]:
    """The float function generated from :func:`TaskSpaceControl` for ``law``, ``dynamics``
    and ``limits``: ``f(workspace, q, eta, r_d, rdot_d, rddot_d) -> (τ, r̃, r̃̇, w, λ², a, s)``,
    its bound vector ``law_params`` the law's ``parameters``: the code is generated (and
    compiled) once per model and law structure and serves every gain set
    (``mm_drake.codegen.Generated``). For dynamics of another scalar type (AutoDiffXd): the
    same interface on :func:`TaskSpaceControl` itself."""
    model = law.model
    if dynamics.scalar_type is not float:
        kind = AUTODIFF if dynamics.scalar_type is AutoDiffXd else SYMBOLIC
        return lambda ws, q, eta, r_d, rdot_d, rddot_d: TaskSpaceControl(
            law, dynamics, ws, q, eta, r_d, rdot_d, rddot_d, kind, limits)
    n, m, p = model.num_positions(), model.num_actuators(), model.num_task_coordinates()

    def Implementation(tape, ws, q, eta, r_d, rdot_d, rddot_d, traced_law):
        return list(TaskSpaceControl(traced_law, dynamics, ws, q, eta, r_d, rdot_d, rddot_d,
                                     TRACE, limits))

    return Generated(
        model, "task_space_control", Implementation,
        {"ws": None, "q": n, "eta": m, "r_d": p, "rdot_d": p, "rddot_d": p},
        given=(dynamics, limits), parametrized={"law_params": law}, bindings=CONTROL_ERRORS,
        doc=f"(tau, r~, r~dot, w, lambda^2, a, s) of eqs. 9-11 for {model.name}, generated "
            "from systems.controller.TaskSpaceControl (law_params: TaskSpaceLaw.parameters)")


def TaskErrorsFunction(law: TaskSpaceLaw, kind: ScalarKind = FLOAT) -> Callable[..., tuple]:
    """``(r̃, r̃̇, w) = f(q, eta, r_d, rdot_d)`` on scalars of ``kind`` (the diagnostic outputs:
    no dynamics, no Drake call): for floats generated from :func:`LawErrors`, for the other
    kinds :func:`LawErrors` itself."""
    model = law.model
    if kind is not FLOAT:
        return lambda q, eta, r_d, rdot_d: LawErrors(law, q, eta, r_d, rdot_d, kind)[:3]
    n, m, p = model.num_positions(), model.num_actuators(), model.num_task_coordinates()

    def Implementation(tape, q, eta, r_d, rdot_d, traced_law):
        e, ed, w, _ = LawErrors(traced_law, q, eta, r_d, rdot_d, TRACE)
        return [e, ed, w]

    # The errors use none of the law's numbers (bound, unused): traced once per structure.
    return Generated(model, "task_space_errors", Implementation,
                     {"q": n, "eta": m, "r_d": p, "rdot_d": p},
                     parametrized={"law_params": law},
                     doc=f"(r~, r~dot, w) for {model.name}, generated from TaskSpaceLaw.Errors")


@TemplateSystem.define("TaskSpaceController_", T_list=(float, AutoDiffXd))
def TaskSpaceController_(T):
    """Template of the task-space controller; ``TaskSpaceController`` is its float instance."""

    class Impl(LeafSystem_[T]):
        """Resolved-acceleration task-space control with an inverse-dynamics inner loop
        (eqs. 9-11).

        .. pydrake_system::

            name: TaskSpaceController
            input_ports:
            - plant_state
            - r_d
            - rdot_d
            - rddot_d
            output_ports:
            - tau
            - posture_error
            - posture_error_rate
            - manipulability

        Ports (sizes: n positions, m actuators, p task coordinates):

        - ``plant_state`` (n + m): [q; η], the plant's state.
        - ``r_d``, ``rdot_d``, ``rddot_d`` (p each): the desired posture and its rates; or,
          with ``desired_input="stacked"``, one port ``desired`` (3p) = [r_d; ṙ_d; r̈_d]
          instead (fed by ``DesiredPostureSource``'s ``desired`` output).
        - ``tau`` (m): eq. 9's generalized actuator forces.
        - ``posture_error`` (p): r̃ = r_d − r, angles wrapped to (−π, π].
        - ``posture_error_rate`` (p): r̃̇ = ṙ_d − B η.
        - ``manipulability`` (1): w = √det(B Bᵀ).
        - ``limit_scale`` (1), only with ``actuator_limits``: the scale s in [0, 1] applied to
          the law's acceleration to keep τ and η within the limits (1: no limit active).

        Each Context holds the controller's own multibody workspace (a cache entry); the error
        outputs come from the law's errors alone (no dynamics).

        The law runs on :func:`ControlModel` of the robot's model: the model itself, or, for a
        base that declares a ``ControlVelocityBasis`` (a wheel-level drive: (v, φ̇)), the same
        robot in those velocities, so that its redundancy resolution, manipulability and
        thresholds are the base-level model's; τ is still the robot's (the wheel torques).

        Args:
            robot: the ``Robot`` controlled.
            Kp, Kd: gains of eq. 10, each a scalar, a p-vector (diagonal) or a symmetric
                positive-definite p × p matrix.
            dynamics: the controller's own ``ReducedDynamics`` of the robot (M, m and the input
                matrix E; default ``robot.MakeDynamics()``); it may differ from the plant's
                (model-error studies: ``robot.MakeDynamics(mass_scale=1.2)``).
            law_options: the law's :class:`~mm_drake.control.task_space.LawOptions` (the
                null-space term, the singularity damping, the joint-limit bands, the weighted
                right inverse; default ``LawOptions()``); ``options``, its fields as
                keywords (``null_space="joint_limits"``, ...), replace some of them
                (:func:`MakeTaskSpaceLaw`: ``position_limits`` default to the robot's joint
                limits without the base's planar pose x, y, φ).
            desired_input: ``"separate"`` (default: ports r_d, rdot_d, rddot_d) or
                ``"stacked"`` (one port ``desired``).
            actuator_limits: None (default: τ as eq. 9 gives it), True (the robot's limits,
                ``robot.ActuatorLimits()``) or an ``ActuatorLimits``: the law's acceleration is
                scaled so that τ and η stay within them (``mm_drake.control.limits``).

        Raises:
            ValueError: bad gains or options, dynamics of another robot. At run time, a NaN or
                inf input (naming the port and the time), a non-finite τ, a singular B Bᵀ
                without damping.
        """

        def _construct(self, robot: Robot, Kp: npt.ArrayLike, Kd: npt.ArrayLike, *,
                       law_options: LawOptions | None = None,
                       dynamics: ReducedDynamics | None = None,
                       desired_input: str = "separate",
                       actuator_limits: ActuatorLimits | bool | None = None,
                       converter: SystemScalarConverter | None = None,
                       _float_dynamics: ReducedDynamics | None = None,
                       **options: object) -> None:
            LeafSystem_[T].__init__(self, converter)
            if not isinstance(robot, Robot):
                raise ValueError(
                    f"robot must be an mm_drake Robot; got {type(robot).__name__}")
            if desired_input not in DESIRED_INPUTS:
                raise ValueError(
                    f"desired_input must be one of {list(DESIRED_INPUTS)}; got {desired_input!r}"
                )
            model = robot.model
            if _float_dynamics is None:
                if dynamics is None:
                    dynamics = robot.MakeDynamics()
                if not isinstance(dynamics, ReducedDynamics) or dynamics.model is not model:
                    raise ValueError(
                        "dynamics must be a ReducedDynamics of the robot's model "
                        "(robot.MakeDynamics(...))")
                _float_dynamics = dynamics
            self._robot = robot
            self._model = model
            self._float_dynamics = _float_dynamics
            self._dynamics = _float_dynamics if T is float else _float_dynamics.ToAutoDiffXd()
            self._law = MakeTaskSpaceLaw(robot, Kp, Kd, law_options, **options)
            self._desired_input = desired_input
            self._limits = CheckActuatorLimits(robot, actuator_limits)
            n, m = model.num_positions(), model.num_actuators()
            p = model.num_task_coordinates()
            self._n, self._m, self._p = n, m, p
            self._kind = FLOAT if T is float else AUTODIFF
            # One function per output for every scalar type, and how its vectors cross.
            self._vectors = VectorsOf(T)
            self._control_fn = TaskSpaceControlFunction(self._law, self._dynamics, self._limits)
            self._errors_fn = TaskErrorsFunction(self._law, self._kind)

            self._state_port = self.DeclareVectorInputPort("plant_state", n + m)
            if desired_input == "separate":
                self._rd_port = self.DeclareVectorInputPort("r_d", p)
                self._rdotd_port = self.DeclareVectorInputPort("rdot_d", p)
                self._rddotd_port = self.DeclareVectorInputPort("rddot_d", p)
                self._desired_port = None
            else:
                self._desired_port = self.DeclareVectorInputPort("desired", 3 * p)
            self._workspace = DeclareWorkspace(self, self._dynamics)
            inputs = {self.input_port_ticket(self.get_input_port(i).get_index())
                      for i in range(self.num_input_ports())}
            # The outputs depend on the inputs only (not on time): Drake recomputes them only
            # when an input changes. One evaluation of the law feeds every output that needs
            # it: τ alone (its port's value is that evaluation's cache), or, with the actuator
            # limits, τ and the limit scale (a cache entry both read).
            if self._limits is None:
                self._control = None
                tau_calc = self._CalcTau
            else:
                self._control = DeclareCached(self, "control law (tau, r~, r~dot, w, lambda^2, "
                                              "a, s)", self._CalcControlEntry, inputs)
                tau_calc = self._CalcTauFromEntry
            self.DeclareVectorOutputPort("tau", m, tau_calc, prerequisites_of_calc=inputs)
            for index, (name, size) in enumerate((("posture_error", p),
                                                  ("posture_error_rate", p),
                                                  ("manipulability", 1))):
                self.DeclareVectorOutputPort(name, size, self._MakeErrorOutput(index),
                                             prerequisites_of_calc=inputs)
            if self._limits is not None:
                self.DeclareVectorOutputPort("limit_scale", 1, self._CalcLimitScale,
                                             prerequisites_of_calc=inputs)

        def _construct_copy(self, other: TaskSpaceController_,
                            converter: SystemScalarConverter | None = None) -> None:
            Impl._construct(self, other._robot, other._law.Kp, other._law.Kd,
                            law_options=other._law.options, desired_input=other._desired_input,
                            actuator_limits=other._limits, converter=converter,
                            _float_dynamics=other._float_dynamics)

        # ---- accessors -------------------------------------------------------------------
        @property
        def robot(self) -> Robot:
            return self._robot

        @property
        def model(self) -> MobileManipulatorModel:
            return self._model

        @property
        def law(self) -> TaskSpaceLaw:
            """The control law (gains, null space, singularity damping)."""
            return self._law

        @property
        def dynamics(self) -> ReducedDynamics:
            """The controller's own ReducedDynamics (of this system's scalar type)."""
            return self._dynamics

        @property
        def actuator_limits(self) -> ActuatorLimits | None:
            """The limits the command is scaled into (None: none)."""
            return self._limits

        @property
        def Kp(self) -> np.ndarray:
            return self._law.Kp

        @property
        def Kd(self) -> np.ndarray:
            return self._law.Kd

        @property
        def null_space(self) -> str:
            return self._law.null_space

        @property
        def singularity_damping(self) -> SingularityDamping:
            return self._law.damping

        def get_plant_state_input_port(self) -> InputPort_[T]:
            return self._state_port

        def PredictedTaskEigenvalues(self) -> np.ndarray:
            """The eigenvalues eq. 10 prescribes."""
            return self._law.PredictedTaskEigenvalues()

        def ControlFunction(self) -> Callable[..., tuple]:
            """The function the "tau" output runs: ``f(workspace, q, eta, r_d, rdot_d,
            rddot_d) -> (τ, r̃, r̃̇, w, λ², a, s)`` on sequences of this system's scalars (not
            checked; ``workspace`` from ``controller.dynamics.CreateWorkspace()``). For floats
            it is generated from :func:`TaskSpaceControl`, the law's gains its bound vector
            ``law_params`` (``mm_drake.codegen.Rebind``), not constants of its code; for
            AutoDiffXd it is :func:`TaskSpaceControl` itself."""
            return self._control_fn

        def CalcControl(self, q: npt.ArrayLike, eta: npt.ArrayLike, r_d: npt.ArrayLike,
                        rdot_d: npt.ArrayLike, rddot_d: npt.ArrayLike) -> dict:
            """The whole control law (eqs. 9-11) at one point, outside a simulation, on
            sequences of this system's scalar type: a dict with ``tau`` (m), ``a`` (m),
            ``posture_error`` (p), ``posture_error_rate`` (p), ``manipulability`` and
            ``damping`` (λ²). For floats it runs the generated function."""
            ws = self._dynamics.multibody_dynamics.DefaultWorkspace()
            args = [self._vectors.Array(list(v)).tolist() for v in (q, eta, r_d, rdot_d, rddot_d)]
            tau, e, ed, w, lam2, a, scale = self._Evaluate(ws, *args)
            return {"tau": list(tau), "a": list(a), "posture_error": list(e),
                    "posture_error_rate": list(ed), "manipulability": w, "damping": lam2,
                    "limit_scale": scale}

        # ---- inputs ----------------------------------------------------------------------
        def _Read(self, port, context):
            """The port's value as a list of scalars; ValueError on NaN/inf."""
            values = self._vectors.Values(port.EvalBasicVector(context))
            if not self._vectors.Finite(values):
                self._RaiseNonFinite(port, context, values)
            return values

        def _RaiseNonFinite(self, port, context, values):
            raw = [Value(v) for v in values]
            bad = [i for i, v in enumerate(raw) if not math.isfinite(v)]
            if not bad:
                return  # the sum overflowed; every entry is finite
            t = Value(context.get_time())
            if port is self._state_port:
                hint = (" (the plant's state: the simulation has diverged or was started from a "
                        "non-finite q0/eta0)")
            elif port is self._desired_port:
                p = self._p
                parts = sorted({("r_d", "rdot_d", "rddot_d")[i // p] for i in bad})
                hint = f" (in {', '.join(parts)}; check the desired trajectory feeding it)"
            else:
                hint = " (check the desired trajectory feeding it)"
            raise ValueError(
                f"TaskSpaceController: input port '{port.get_name()}' holds non-finite values "
                f"at t = {t!r} s: entries {bad} of {raw}{hint}"
            )

        def _ReadInputs(self, context):
            """(q, η, r_d, ṙ_d, r̈_d) as lists of scalars, checked finite (once for all the
            inputs, then, if that fails, port by port to name the one)."""
            vectors, n, p = self._vectors, self._n, self._p
            x = vectors.Values(self._state_port.EvalBasicVector(context))
            if self._desired_port is None:
                ports = (self._state_port, self._rd_port, self._rdotd_port, self._rddotd_port)
                d = [v for port in ports[1:] for v in vectors.Values(port.EvalBasicVector(context))]
            else:
                ports = (self._state_port, self._desired_port)
                d = vectors.Values(self._desired_port.EvalBasicVector(context))
            if not vectors.Finite(x + d):
                for port in ports:
                    self._Read(port, context)
            return x[:n], x[n:], d[:p], d[p:2 * p], d[2 * p:]

        # ---- eqs. 9-11 ---------------------------------------------------------------------
        def _Evaluate(self, ws, q, eta, r_d, rdot_d, rddot_d):
            try:
                return self._control_fn(ws, q, eta, r_d, rdot_d, rddot_d)
            except (SingularTaskJacobianError, SingularInputMatrixError,
                    NotPositiveDefiniteError) as err:
                raise type(err)(f"TaskSpaceController at q = {[Value(x) for x in q]}: "
                                f"{err}") from None

        def _Control(self, context):
            """The law's whole evaluation (τ, r̃, r̃̇, w, λ², a, s) at the inputs; a non-finite
            τ raises."""
            inputs = self._ReadInputs(context)
            result = self._Evaluate(self._workspace.Eval(context), *inputs)
            if not self._vectors.Finite(result[0]):
                q, eta, r_d = inputs[:3]
                raise ValueError(
                    f"TaskSpaceController: non-finite tau = {[Value(v) for v in result[0]]} at "
                    f"t = {Value(context.get_time())!r} s, q = {[Value(v) for v in q]}, eta = "
                    f"{[Value(v) for v in eta]}, r_d = {[Value(v) for v in r_d]}; check the "
                    "controller's dynamics (M, m)")
            return result

        def _CalcControlEntry(self, context, value):
            value.set_value(self._Control(context))

        def _CalcTau(self, context, output):
            output.SetFromVector(self._vectors.Array(self._Control(context)[0]))

        def _CalcTauFromEntry(self, context, output):
            output.SetFromVector(self._vectors.Array(self._control.Eval(context)[0]))

        def _CalcLimitScale(self, context, output):
            output.SetFromVector(self._vectors.Array([self._control.Eval(context)[6]]))

        def _MakeErrorOutput(self, index):
            """r̃ (0), r̃̇ (1) or w (2), from the law's errors alone (no dynamics)."""
            def Calc(context, output):
                q, eta, r_d, rdot_d, _ = self._ReadInputs(context)
                values = self._errors_fn(q, eta, r_d, rdot_d)[index]
                output.SetFromVector(self._vectors.Array([values] if index == 2 else values))

            return Calc

    return Impl


TaskSpaceController = TaskSpaceController_[None]
