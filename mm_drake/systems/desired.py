"""The desired posture r_d(t) and its rates as a Drake system (the controller's reference)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem
from pydrake.trajectories import Trajectory

from mm_drake.kinematics.scalar import Value
from mm_drake.systems.vectors import VectorsOf
from mm_drake.trajectories import DesiredTrajectory, EvalDesired

if TYPE_CHECKING:
    from pydrake.systems.framework import SystemScalarConverter

__all__ = ["DesiredPostureSource", "DesiredPostureSource_"]


@TemplateSystem.define("DesiredPostureSource_", T_list=(float, AutoDiffXd))
def DesiredPostureSource_(T):
    """Template of the desired-posture source; ``DesiredPostureSource`` is its float instance."""

    class Impl(LeafSystem_[T]):
        """``(r_d, ṙ_d, r̈_d)`` from a Drake trajectory through ``trajectories.EvalDesired``.

        .. pydrake_system::

            name: DesiredPostureSource
            output_ports:
            - r_d
            - rdot_d
            - rddot_d
            - desired

        Each port evaluates the trajectory (one closed-form evaluation gives all three) and Drake
        caches the port's value per time; ``desired`` (3p) = [r_d; ṙ_d; r̈_d] stacks them for a
        controller built with ``desired_input="stacked"`` (one port read per evaluation). A
        time outside the trajectory's span raises ValueError naming the port, the time and the
        span (unless the trajectory holds, ``hold=True``): never a silent extrapolation.

        Args:
            trajectory: a ``DesiredTrajectory`` (closed form) or any one-column Drake
                ``Trajectory`` with derivatives (e.g. a ``PiecewisePolynomial``).
        """

        def _construct(self, trajectory: Trajectory,
                       converter: SystemScalarConverter | None = None) -> None:
            LeafSystem_[T].__init__(self, converter)
            if not isinstance(trajectory, Trajectory):
                raise ValueError(
                    "trajectory must be a pydrake.trajectories.Trajectory (e.g. an "
                    f"mm_drake.trajectories.Circle); got {type(trajectory).__name__}"
                )
            if trajectory.cols() != 1 or trajectory.rows() < 1:
                raise ValueError(
                    f"trajectory must be a column (p x 1) of task coordinates; got "
                    f"{trajectory.rows()} x {trajectory.cols()}"
                )
            if not isinstance(trajectory, DesiredTrajectory) and not trajectory.has_derivative():
                raise ValueError(f"trajectory {trajectory!r} has no derivatives; ṙ_d and r̈_d "
                                 "are needed")
            self._trajectory = trajectory
            self._stacked_fast = isinstance(trajectory, DesiredTrajectory)
            self._vectors = VectorsOf(T)
            if T is float and hasattr(trajectory, "StackedRowsFunction"):
                trajectory.StackedRowsFunction()  # generated now, with the other systems' code
            p = trajectory.rows()
            self._p = p
            time = {self.time_ticket()}
            self._ports = [
                self.DeclareVectorOutputPort(name, p, self._MakeCalc(i),
                                             prerequisites_of_calc=time)
                for i, name in enumerate(("r_d", "rdot_d", "rddot_d"))
            ]
            self._ports.append(self.DeclareVectorOutputPort(
                "desired", 3 * p, self._MakeCalc(3), prerequisites_of_calc=time))

        def _construct_copy(self, other: DesiredPostureSource_,
                            converter: SystemScalarConverter | None = None) -> None:
            Impl._construct(self, other._trajectory, converter=converter)

        @property
        def trajectory(self) -> Trajectory:
            return self._trajectory

        def _Stacked(self, context, name):
            """[r_d; ṙ_d; r̈_d] at the context's time, as one list of floats: the closed form
            in one evaluation for a ``DesiredTrajectory``, else ``EvalDesired``'s three
            parts; outside the trajectory's span a ValueError naming the port and the time."""
            t = Value(context.get_time())
            try:
                if self._stacked_fast:
                    try:
                        return self._trajectory.EvalStacked(t)
                    except ValueError:
                        EvalDesired(self._trajectory, t)  # raises, in EvalDesired's words
                return [float(v) for part in EvalDesired(self._trajectory, t) for v in part]
            except ValueError as err:
                raise ValueError(f"DesiredPostureSource, output port '{name}' at t = {t!r} s: "
                                 f"{err}") from err

        def _MakeCalc(self, index):
            """The output ``index``: r_d (0), ṙ_d (1), r̈_d (2) or all three stacked (3); one
            code path for every scalar type (the rates are of time, not of the state: constants
            for AutoDiffXd)."""
            p = self._p
            name = ("r_d", "rdot_d", "rddot_d", "desired")[index]
            part = slice(0, 3 * p) if index == 3 else slice(index * p, (index + 1) * p)
            vectors = self._vectors

            def Calc(context, output):
                output.SetFromVector(vectors.Array(self._Stacked(context, name)[part]))

            return Calc

    return Impl


DesiredPostureSource = DesiredPostureSource_[None]
