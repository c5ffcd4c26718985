"""The wheeled mobile manipulator as a Drake system: the reduced dynamics of eq. 8.

State x = [q; η] (n + m): the chain's coordinates q and the actuator velocities η. Input τ (m)
enters through the input matrix E (default E = S). Dynamics (eq. 8):

    q̇ = S(q) η,        η̇ = M(q)⁻¹ (S(q)ᵀ E(q) τ − m(q, η)),

with M = Sᵀ D S and m = Sᵀ ((D Ṡ + C S) η + g) from the robot's ``ReducedDynamics`` (D, C q̇, g
from Drake's MultibodyPlant of the robot's description). The constraints A(q)ᵀ q̇ = 0 hold by
construction (Aᵀ S = 0, eq. 3); the constraint force λ of eq. 7 is an output.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.symbolic import Expression
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from mm_drake.dynamics.reduced import ReducedDynamics
from mm_drake.kinematics.model import MobileManipulatorModel
from mm_drake.kinematics.scalar import AUTODIFF, FLOAT, SYMBOLIC, AsVector, Value
from mm_drake.robots.robot import Robot
from mm_drake.systems.vectors import VectorsOf
from mm_drake.systems.workspace import DeclareWorkspace

if TYPE_CHECKING:
    import numpy.typing as npt
    from pydrake.systems.framework import (
        Context_,
        ContinuousState_,
        InputPort_,
        SystemScalarConverter,
    )

__all__ = ["MobileManipulatorPlant", "MobileManipulatorPlant_"]

_KIND_OF_T = {float: FLOAT, AutoDiffXd: AUTODIFF, Expression: SYMBOLIC}


def _CheckDynamics(robot, dynamics):
    if not isinstance(robot, Robot):
        raise ValueError(
            f"robot must be an mm_drake Robot (e.g. mm_drake.robots.PioneerCyton5Dof()); got "
            f"{type(robot).__name__}")
    if dynamics is None:
        return robot.MakeDynamics()
    if not isinstance(dynamics, ReducedDynamics):
        raise ValueError(f"dynamics must be a ReducedDynamics; got {type(dynamics).__name__}")
    if dynamics.model is not robot.model:
        raise ValueError(
            f"the dynamics were built on another model ({dynamics.model!r}); the robot's model "
            f"is {robot.model!r}: use robot.MakeDynamics(...)")
    if dynamics.scalar_type is not float:
        raise ValueError("give the plant float dynamics; ToAutoDiffXd() converts the plant")
    return dynamics


def _ConvertDynamics(dynamics: ReducedDynamics, T) -> ReducedDynamics:
    if T is float:
        return dynamics
    return dynamics.ToAutoDiffXd() if T is AutoDiffXd else dynamics.ToSymbolic()


@TemplateSystem.define("MobileManipulatorPlant_")
def MobileManipulatorPlant_(T):
    """The template; ``MobileManipulatorPlant`` is its float instantiation."""

    class Impl(LeafSystem_[T]):
        """A wheeled mobile manipulator: the reduced dynamics of eq. 8 as a Drake system.

        .. pydrake_system::

            name: MobileManipulatorPlant
            input_ports:
            - tau
            output_ports:
            - state
            - q
            - eta
            - qdot
            - r
            - rdot
            - lambda

        Continuous state x = [q; η] (n + m; default 0): q the chain's coordinates (for the
        paper's robot (x, y, φ, θ4, θ5)), η the actuator velocities ((v, φ̇, θ̇4, θ̇5)).
        Dynamics (eq. 8): q̇ = S(q) η, η̇ = M(q)⁻¹ (Sᵀ E τ − m(q, η)).

        Ports:
            - ``tau`` (m): the actuator forces τ of eq. 7 (for E = S on a differential drive:
              the force along the heading [N], then torques [N m]).
            - ``state`` (n + m): x = [q; η].  ``q`` (n), ``eta`` (m): its parts.
            - ``qdot`` (n): q̇ = S(q) η (eq. 2).
            - ``r`` (p): the task posture r = f(q) (eq. 4).  ``rdot`` (p): ṙ = B(q) η (eq. 6).
            - ``lambda`` (k): the constraint force λ of eq. 7 (for a differential drive the
              floor's lateral force on the wheels, N, positive toward the base's right; see
              ``mm_drake.dynamics.reduced``). The only output that depends on ``tau``.

        Every output except ``lambda`` depends on the state only (no direct feedthrough), so a
        controller may close the loop from any of them to ``tau``.

        Args:
            robot: the ``Robot`` (its kinematic model and its dynamics' description).
            dynamics: the robot's ``ReducedDynamics`` (default ``robot.MakeDynamics()``; e.g.
                ``robot.MakeDynamics(input_matrix=E)`` for another input matrix).

        Scalar types: ``ToAutoDiffXd()`` and ``ToSymbolic()`` work. A float plant's
        derivatives and outputs run functions generated from the equations' one
        implementation (``ReducedDynamics.StateDerivativeFunction`` and the model's
        ``PlantOutputsFunction``); the other scalar types run that implementation itself.
        Each Context of the plant holds its own multibody workspace (a cache entry), so
        simulations of one diagram in several threads do not interfere.

        Errors: a NaN or inf in the state or in τ when the derivatives or outputs are evaluated
        raises (RuntimeError for the state, ValueError for τ), naming the entries and the time.
        """

        def _construct(self, robot: Robot, dynamics: ReducedDynamics | None = None,
                       converter: SystemScalarConverter | None = None) -> None:
            LeafSystem_[T].__init__(self, converter)
            source = _CheckDynamics(robot, dynamics)
            self._robot = robot
            self._model = model = robot.model
            self._source_dynamics = source
            self._dynamics = _ConvertDynamics(source, T)
            self._kind = _KIND_OF_T[T]
            n, m = model.num_positions(), model.num_actuators()
            k, p = model.num_constraints(), model.num_task_coordinates()
            self._n, self._m, self._k, self._p = n, m, k, p
            self._workspace = DeclareWorkspace(self, self._dynamics)

            state_index = self.DeclareContinuousState(n + m)
            self._tau_port = self.DeclareVectorInputPort("tau", m)
            self.DeclareStateOutputPort("state", state_index)
            state_only = {self.xc_ticket()}
            self.DeclareVectorOutputPort("q", n, self._CalcQ, prerequisites_of_calc=state_only)
            self.DeclareVectorOutputPort("eta", m, self._CalcEta,
                                         prerequisites_of_calc=state_only)
            self.DeclareVectorOutputPort("qdot", n, self._MakeOutput(0),
                                         prerequisites_of_calc=state_only)
            self.DeclareVectorOutputPort("r", p, self._MakeOutput(1),
                                         prerequisites_of_calc=state_only)
            self.DeclareVectorOutputPort("rdot", p, self._MakeOutput(2),
                                         prerequisites_of_calc=state_only)
            self.DeclareVectorOutputPort(
                "lambda", k, self._CalcLambda,
                prerequisites_of_calc={self.xc_ticket(),
                                       self.input_port_ticket(self._tau_port.get_index())})
            # One function per port for every scalar type, and how its vectors cross.
            self._vectors = VectorsOf(T)
            self._derivatives_fn = self._dynamics.StateDerivativeFunction()
            self._lambda_fn = self._dynamics.ConstraintForceFunction()
            self._outputs_fn = model.PlantOutputsFunction(self._kind)

        def _construct_copy(self, other: MobileManipulatorPlant_,
                            converter: SystemScalarConverter | None = None) -> None:
            Impl._construct(self, other._robot, dynamics=other._source_dynamics,
                            converter=converter)

        # ---- accessors ---------------------------------------------------------------
        @property
        def robot(self) -> Robot:
            return self._robot

        @property
        def model(self) -> MobileManipulatorModel:
            return self._model

        @property
        def dynamics(self) -> ReducedDynamics:
            """The ReducedDynamics of this plant's scalar type."""
            return self._dynamics

        def get_tau_input_port(self) -> InputPort_[T]:
            return self._tau_port

        # ---- state helpers -------------------------------------------------------------
        def SetStateInContext(self, context: Context_[T], q: npt.ArrayLike,
                              eta: npt.ArrayLike) -> None:
            """Writes x = [q; η] into this plant's (or its subsystem) context.

            Raises ValueError naming q or eta for a wrong shape or NaN/inf entries."""
            self.ValidateContext(context)
            q = self._StateVector(q, self._n, "q")
            eta = self._StateVector(eta, self._m, "eta")
            context.get_mutable_continuous_state_vector().SetFromVector(
                np.concatenate([q, eta]))

        def GetStateFromContext(self, context: Context_[T]) -> tuple[np.ndarray, np.ndarray]:
            """(q, η) copied from this plant's context."""
            self.ValidateContext(context)
            x = context.get_continuous_state_vector().CopyToVector()
            return x[: self._n].copy(), x[self._n:].copy()

        def _StateVector(self, x, size, name):
            arr, kind = AsVector(x, size, name)
            if kind is self._kind:
                return arr
            if kind is not FLOAT:
                raise ValueError(
                    f"{name} holds {kind} scalars; this is a MobileManipulatorPlant_["
                    f"{T.__name__}]"
                )
            cls = AutoDiffXd if T is AutoDiffXd else Expression
            return np.array([cls(float(v)) for v in arr], dtype=object)

        # ---- reading and checking ------------------------------------------------------
        # The state is read from the context, not through the (cached) "state" port: Drake's
        # FSAL integrators (runge_kutta5, bogacki_shampine3) evaluate the first derivative
        # after a rejected step with that port's value out of date.
        def _ReadState(self, context):
            """x as a list of scalars, checked finite (RuntimeError naming the entries)."""
            x = self._vectors.Values(context.get_continuous_state_vector())
            if not self._vectors.Finite(x):
                self._CheckFinite(context, x, "state x = [q; eta]", RuntimeError)
            return x

        def _ReadStateAndTau(self, context):
            """(x, τ) as lists of scalars, checked finite once for both (the hot path), then,
            if that fails, each by name (RuntimeError for x, ValueError for τ)."""
            vectors = self._vectors
            x = vectors.Values(context.get_continuous_state_vector())
            tau = vectors.Values(self._tau_port.EvalBasicVector(context))
            if not vectors.Finite(x + tau):
                self._CheckFinite(context, x, "state x = [q; eta]", RuntimeError)
                self._CheckFinite(context, tau, "input tau", ValueError)
            return x, tau

        def _CheckFinite(self, context, x, what, error):
            values = np.array([Value(v) for v in x], dtype=float)
            finite = np.isfinite(values)
            if finite.all():
                return  # The float check's sum overflowed; the entries are finite.
            bad = np.flatnonzero(~finite).tolist()
            raise error(
                f"{self.get_name() or 'MobileManipulatorPlant'}: the {what} is not finite at "
                f"t = {float(Value(context.get_time()))!r} s: entries {bad} are "
                f"{values[bad].tolist()} (of {values.tolist()}); the simulation diverged or "
                "was given a non-finite value"
            )

        # ---- dynamics (eq. 8) ----------------------------------------------------------
        def DoCalcTimeDerivatives(self, context: Context_[T],
                                  derivatives: ContinuousState_[T]) -> None:
            n = self._n
            ws = self._workspace.Eval(context)
            x, tau = self._ReadStateAndTau(context)
            derivatives.SetFromVector(self._vectors.Array(
                self._derivatives_fn(ws, x[:n], x[n:], tau)))

        # ---- outputs -------------------------------------------------------------------
        def _CalcQ(self, context, output):
            output.SetFromVector(self._vectors.Array(self._ReadState(context)[: self._n]))

        def _CalcEta(self, context, output):
            output.SetFromVector(self._vectors.Array(self._ReadState(context)[self._n:]))

        def _MakeOutput(self, index):
            """qdot (0), r (1) or rdot (2)."""
            def Calc(context, output):
                x = self._ReadState(context)
                n = self._n
                output.SetFromVector(self._vectors.Array(self._outputs_fn(x[:n], x[n:])[index]))

            return Calc

        def _CalcLambda(self, context, output):
            x, tau = self._ReadStateAndTau(context)
            n = self._n
            ws = self._workspace.Eval(context)
            output.SetFromVector(self._vectors.Array(self._lambda_fn(ws, x[:n], x[n:], tau)))

    return Impl


#: The float plant: ``MobileManipulatorPlant(robot, dynamics=None)``.
MobileManipulatorPlant = MobileManipulatorPlant_[None]
