"""The model the task-space law runs on, and the law's acceleration and errors at the robot's
own actuator velocities.

A wheel-level base (``mm_drake.kinematics.wheel_base``) drives its wheels, but the law of
eqs. 10-11 resolves its redundancy in the base's (v, φ̇) (a ``ControlVelocityBasis``): the law then
runs on :func:`ControlModel`, the same robot with its base's actuator velocities in that basis, and
:func:`LawAcceleration` / :func:`LawErrors` convert η to the law's velocities and its
acceleration back, so that every controller (the analytic one, the sampled one, the QP) gives
and takes the robot's own η.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from mm_drake.codegen import Cached
from mm_drake.kinematics.model import MobileManipulatorModel
from mm_drake.kinematics.wheel_base import VelocityBasisBase

if TYPE_CHECKING:
    from mm_drake.control.task_space import TaskSpaceLaw
    from mm_drake.kinematics.scalar import Scalar, ScalarKind

__all__ = ["ControlModel", "LawAcceleration", "LawErrors"]


def ControlModel(model: MobileManipulatorModel) -> MobileManipulatorModel:
    """The model the task-space law runs on: ``model`` itself, or, when its base declares a
    ``ControlVelocityBasis`` (a wheel-level base: (v, φ̇)), the same robot with its actuator
    velocities in that basis (a ``VelocityBasisBase``; cached per model)."""
    basis = model.base.ControlVelocityBasis()
    if basis is None:
        return model
    N_b, names = basis

    def Build():
        return MobileManipulatorModel(model.chain, VelocityBasisBase(model.base, N_b, names),
                                      task=model.task, name=f"{model.name} (control velocities)")

    return Cached(model, "control_model", Build)


def _ToLaw(law, eta):
    """η in the law's actuator velocities (unchanged unless its model's base is a
    VelocityBasisBase)."""
    base = law.model.base
    if not isinstance(base, VelocityBasisBase):
        return list(eta)
    mb = base.num_actuators()
    return base.ToBasis(eta[:mb]) + list(eta[mb:])


def _FromLaw(law, a):
    base = law.model.base
    if not isinstance(base, VelocityBasisBase):
        return a
    mb = base.num_actuators()
    return base.FromBasis(a[:mb]) + list(a[mb:])


def LawErrors(law: TaskSpaceLaw, q: Sequence[Scalar], eta: Sequence[Scalar],
              r_d: Sequence[Scalar], rdot_d: Sequence[Scalar], kind: ScalarKind) -> tuple:
    """``law.Errors`` at the robot's η (converted to the law's velocities)."""
    return law.Errors(q, _ToLaw(law, eta), r_d, rdot_d, kind)


def LawAcceleration(law: TaskSpaceLaw, q: Sequence[Scalar], eta: Sequence[Scalar],
                    r_d: Sequence[Scalar], rdot_d: Sequence[Scalar], rddot_d: Sequence[Scalar],
                    kind: ScalarKind) -> tuple:
    """Eq. 11 at the robot's η: ``law.Acceleration`` with η converted to the law's actuator
    velocities (a :func:`ControlModel`'s) and the acceleration converted back; returns
    (a (m, the robot's), e, ė, w, λ²)."""
    a, e, ed, w, lam2 = law.Acceleration(q, _ToLaw(law, eta), r_d, rdot_d, rddot_d, kind)
    return _FromLaw(law, a), e, ed, w, lam2
