"""The paper's example (Section 5): a Pioneer 3-DX differential-drive base carrying two joints
of a Cyton arm, 5 DOF in all.

q = (x, y, φ, θ4, θ5) = (d1, d2, θ3, θ4, θ5): the base's floor coordinates (the midpoint of the
driven wheels' axle), its heading, and the two arm joints. η = (v, φ̇, θ̇4, θ̇5).

Table 1 (standard DH; lengths in m here, mm in the paper):

=  =====  =====  ======  =====  =========
i  α_i    a_i    θ_i     d_i    joint
=  =====  =====  ======  =====  =========
1  -π/2   0      0       d1     prismatic
2  π/2    0      -π/2    d2     prismatic
3  0      0      θ3      0.237  revolute
4  0      0.150  θ4      0      revolute
5  0      0.168  θ5      0      revolute
=  =====  =====  ======  =====  =========

Frame {0} is Ry(π/2) of the world (z0 along the world's X, x0 along -Z), so that d1 moves
along X and d2 along Y; frame {2} then has the world's orientation and joint 3 turns about the
vertical. (Table 1 read in the standard convention, the one of the 1996 toolbox the paper
used; :func:`PaperTable1ReadAsModified` is the other reading.) E is frame {5}.

The same robot for Drake's MultibodyPlant — its masses, inertias and geometry — is
``pioneer_cyton_5dof.urdf`` beside this file (the sources of its numbers are in its header).

The wheel level (``PioneerCyton5Dof(wheel_level=True)``,
:mod:`mm_drake.kinematics.wheel_base`): q gains the driven wheels' angles, q = (x, y, φ, θ4, θ5,
θ_L, θ_R), η = (θ̇_L, θ̇_R, θ̇4, θ̇5), τ = (the wheel motor torques, the arm torques), k = 3. The
URDF lumps the wheels into the 9 kg body;
the wheel-level description is that file with the two driven wheels split out of the body
(:func:`mm_drake.description.wheels.SplitWheels`: the body without them plus them welded is the
file's body, so the base-level model is unchanged) and the caster given a collision sphere.
The wheel data (:data:`PIONEER_WHEELS`):

- radius 0.0975 m: the Pioneer 3-DX's published 195 mm drive-wheel diameter;
- track 0.333 m: the wheel centres at ±0.1665 m, where the URDF draws them (the published
  381 mm width less a 48 mm tyre, an estimate, flush with it). For comparison, the
  manufacturer's ARIA software gives the P3-DX an odometry constant (DiffConvFactor
  0.0056 /mm) that corresponds to an effective 357 mm;
- velocity limit 12.31 rad/s: the published top speed 1.2 m/s over the radius;
- effort limit 2.925 N m: ESTIMATE (no published torque), half of the URDF's 60 N traction
  estimate at the wheel radius;
- mass 0.5 kg per wheel, a uniform 195 × 48 mm cylinder (spin inertia 2.38e-3 kg m²):
  ESTIMATES. The motors' rotors, geared to the wheels, are not modelled (they are inside the
  body and would add reflected inertia to each wheel's spin);
- the rear caster: a 75 mm wheel (estimate) 0.20 m behind the axle, as the URDF draws it; in
  the contact twin a frictionless collision sphere of that radius rigid with the body (a
  swivel caster offers no resistance along the floor).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

from pydrake.math import RigidTransform, RotationMatrix

from mm_drake.description.edit import WithoutElements, WithWeldedSphere
from mm_drake.description.wheels import (
    CollisionSphere,
    DifferentialDriveWheels,
    SplitWheels,
    WheelPart,
)
from mm_drake.dynamics.mass_properties import (
    ValidateParsedMasses,
    ValidateUrdfStringMassProperties,
)
from mm_drake.kinematics.bases import DifferentialDriveBase
from mm_drake.kinematics.chain import MODIFIED, STANDARD, SerialChain
from mm_drake.kinematics.model import MobileManipulatorModel
from mm_drake.kinematics.wheel_base import ActuatedJointsInputMatrix, DifferentialDriveWheelBase
from mm_drake.robots.robot import CheckReference, Robot

if TYPE_CHECKING:
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import ModelInstanceIndex

    from mm_drake.description.tree import UrdfDescription
    from mm_drake.kinematics.tasks import TaskPosture

__all__ = [
    "PAPER_TABLE_1",
    "PIONEER_CASTER",
    "PIONEER_CYTON_5DOF_JOINT_NAMES",
    "PIONEER_CYTON_5DOF_URDF",
    "PIONEER_WHEELS",
    "PioneerWheelLevelUrdf",
    "PaperTable1ReadAsModified",
    "PioneerCyton5Dof",
]

#: The robot's description for Drake (masses, inertias, geometry), shipped with the package.
PIONEER_CYTON_5DOF_URDF = Path(__file__).resolve().parent / "pioneer_cyton_5dof.urdf"
#: The URDF's joints in the order of q = (x, y, φ, θ4, θ5) (Table 1's joints 1-5).
PIONEER_CYTON_5DOF_JOINT_NAMES = ("base_x", "base_y", "base_yaw", "joint4", "joint5")
#: The URDF link whose frame is the end-effector frame E (DH frame 5, at the tip of link 5).
PIONEER_CYTON_5DOF_END_EFFECTOR = "end_effector"

HALF_PI = math.pi / 2

#: Body height of the Pioneer 3-DX (published: 237 mm), the height of the arm's joints.
BASE_HEIGHT = 0.237
#: Lengths of the two arm links used (the paper's a4, a5).
LINK4_LENGTH = 0.150
LINK5_LENGTH = 0.168

#: The paper's Table 1 as (α, a, θ, d, kind, name) rows, standard DH, SI units.
PAPER_TABLE_1 = (
    (-HALF_PI, 0.0, 0.0, 0.0, "prismatic", "x"),
    (HALF_PI, 0.0, -HALF_PI, 0.0, "prismatic", "y"),
    (0.0, 0.0, 0.0, BASE_HEIGHT, "revolute", "phi"),
    (0.0, LINK4_LENGTH, 0.0, 0.0, "revolute", "theta4"),
    (0.0, LINK5_LENGTH, 0.0, 0.0, "revolute", "theta5"),
)

#: The same robot in the modified (Craig) convention: rows (α_{i-1}, a_{i-1}, θ_i, d_i), with
#: link 5's length moved into the tool transform. It gives the same X_WE as Table 1 (tested).
_MODIFIED_TABLE = (
    (0.0, 0.0, 0.0, 0.0, "prismatic", "x"),
    (-HALF_PI, 0.0, -HALF_PI, 0.0, "prismatic", "y"),
    (HALF_PI, 0.0, 0.0, BASE_HEIGHT, "revolute", "phi"),
    (0.0, 0.0, 0.0, 0.0, "revolute", "theta4"),
    (0.0, LINK4_LENGTH, 0.0, 0.0, "revolute", "theta5"),
)


#: Drive wheels of the Pioneer 3-DX (see the module docstring for the sources).
WHEEL_RADIUS = 0.0975
WHEEL_TRACK = 0.333
_WHEEL_COMMON = dict(radius=WHEEL_RADIUS, width=0.048, mass=0.5, effort_limit=2.925,
                     velocity_limit=round(1.2 / WHEEL_RADIUS, 4))
PIONEER_WHEELS = (
    WheelPart(link="left_wheel", joint="left_wheel_joint",
              xyz=(0.0, 0.5 * WHEEL_TRACK, WHEEL_RADIUS), **_WHEEL_COMMON),
    WheelPart(link="right_wheel", joint="right_wheel_joint",
              xyz=(0.0, -0.5 * WHEEL_TRACK, WHEEL_RADIUS), **_WHEEL_COMMON),
)
#: The rear caster as a collision sphere rigid with the body (frictionless in the twin).
PIONEER_CASTER = CollisionSphere(name="caster", xyz=(-0.2, 0.0, 0.0375), radius=0.0375)
#: The base body's visuals that the wheel links draw instead at the wheel level.
_LUMPED_WHEEL_VISUALS = ("left_wheel", "right_wheel")
#: The wheel joints in the order of the model's last two coordinates (θ_L, θ_R).
PIONEER_WHEEL_JOINTS = ("left_wheel_joint", "right_wheel_joint")


#: The radius [m] of the payload sphere (``PioneerCyton5Dof(wheel_level=True, payload=...)``).
PAYLOAD_RADIUS = 0.03


def PioneerWheelLevelUrdf(payload: float = 0.0) -> str:
    """The wheel-level description: ``pioneer_cyton_5dof.urdf`` with the driven wheels split
    out of ``base_link`` and the caster's collision sphere (see the module docstring); with
    ``payload`` > 0 [kg], a uniform sphere of that mass (radius 0.03 m) held at the end
    effector (a link ``payload`` welded to ``end_effector``)."""
    text = SplitWheels(PIONEER_CYTON_5DOF_URDF.read_text(), "base_link", PIONEER_WHEELS,
                       spheres=(PIONEER_CASTER,), remove_visuals=_LUMPED_WHEEL_VISUALS)
    if isinstance(payload, bool) or not isinstance(payload, (int, float)) or \
            not math.isfinite(payload) or payload < 0.0:
        raise ValueError(f"payload must be a mass >= 0 kg; got {payload!r}")
    if payload == 0.0:
        return text
    return WithWeldedSphere(text, PIONEER_CYTON_5DOF_END_EFFECTOR, "payload", "payload_weld",
                            payload, PAYLOAD_RADIUS)


def _X_W0() -> RigidTransform:
    """Frame {0} in the world: Ry(π/2)."""
    return RigidTransform(RotationMatrix.MakeYRotation(HALF_PI), [0.0, 0.0, 0.0])


def PaperTable1ReadAsModified() -> SerialChain:
    """Table 1's numbers read literally in the modified (Craig) convention, for comparison.

    Under this reading joints 2 and 3 share one axis, so the chain cannot be a planar base:
    ``MobileManipulatorModel`` refuses it (see the tests). The standard reading is the paper's.
    """
    return SerialChain(PAPER_TABLE_1, convention=MODIFIED, X_W0=_X_W0())


class PioneerCyton5Dof(Robot):
    """The paper's 5-DOF mobile manipulator (Section 5, Table 1, Figure 1): its kinematic model
    from Table 1 and its dynamics from ``pioneer_cyton_5dof.urdf``.

    Args:
        task: the task posture r (default the planar pose (x_E, y_E, φ_E), p = 3, one degree
            of redundancy; ``"position_xy"`` gives p = 2).
        convention: ``"standard"`` (Table 1 as printed, the default) or ``"modified"`` (an
            equivalent modified-DH table of the same robot).
        wheel_level: the wheel-level model (see the module docstring); default False, the
            paper's base-level model.
        payload: at the wheel level, a mass [kg] held at the end effector (default 0).
    """

    def __init__(self, task: str | TaskPosture = "planar_pose", convention: str = STANDARD, *,
                 wheel_level: bool = False, payload: float = 0.0) -> None:
        if convention == STANDARD:
            chain = SerialChain(PAPER_TABLE_1, convention=STANDARD, X_W0=_X_W0())
        elif convention == MODIFIED:
            chain = SerialChain(_MODIFIED_TABLE, convention=MODIFIED, X_W0=_X_W0(),
                                X_nE=RigidTransform([LINK5_LENGTH, 0.0, 0.0]))
        else:
            raise ValueError(
                f"unknown DH convention {convention!r}; expected 'standard' or 'modified'"
            )
        if not isinstance(wheel_level, bool):
            raise ValueError(f"wheel_level must be True or False; got {wheel_level!r}")
        self._wheel_level = wheel_level
        self._wheel_urdf = None
        if payload != 0.0 and not wheel_level:
            raise ValueError("payload is for the wheel-level model (wheel_level=True); the "
                             "base-level description is the paper's robot as it is")
        self._payload = payload
        if wheel_level:
            self._wheel_urdf = PioneerWheelLevelUrdf(payload)
        if wheel_level:
            base = DifferentialDriveWheelBase(WHEEL_RADIUS, WHEEL_TRACK)
            model = MobileManipulatorModel(chain, base, task=task,
                                           name="Pioneer 3-DX + Cyton (5 DOF, wheel level)")
            positions = PIONEER_CYTON_5DOF_JOINT_NAMES + PIONEER_WHEEL_JOINTS
            input_matrix = ActuatedJointsInputMatrix(model)
        else:
            model = MobileManipulatorModel(chain, DifferentialDriveBase(), task=task,
                                           name="Pioneer 3-DX + Cyton (5 DOF)")
            positions = PIONEER_CYTON_5DOF_JOINT_NAMES
            input_matrix = None
        super().__init__(model, PIONEER_CYTON_5DOF_URDF,
                         end_effector=PIONEER_CYTON_5DOF_END_EFFECTOR,
                         plant_positions=positions, input_matrix=input_matrix)
        self._task_name = task
        self._convention = convention

    @property
    def convention(self) -> str:
        return self._convention

    def CheckReference(self) -> CheckReference:
        """The paper's robot offers its verification the Figure 2 start (B of full rank along
        the whole Figure 2 circle; a wheel-level model's wheels at 0 and rolling at (v, φ̇)),
        that circle for the planar-pose task, its closed-form p_WE(q) and Table 1 read in the
        other DH convention."""
        q0, eta0 = [0.90, -0.40, 1.45, 0.25, -0.25], [0.1, 0.5, -0.1, 0.2]
        linearization_q = [0.3, -0.2, 0.4, 0.5, -0.3]
        if self._wheel_level:
            wheels = self.model.base.BaseVelocityToWheelRates(eta0[0], eta0[1])
            q0, eta0 = q0 + [0.0, 0.0], [*wheels, *eta0[2:]]
            linearization_q = linearization_q + [0.0, 0.0]
        other = MODIFIED if self._convention == STANDARD else STANDARD
        task, wheel_level = self.model.task, self._wheel_level
        return CheckReference(
            start=(tuple(float(v) for v in q0), tuple(float(v) for v in eta0)),
            linearization_q=tuple(linearization_q),
            planar_circle=((0.0, 0.0), 1.0, 20.0),
            paper_closed_form=True,
            other_convention=lambda: PioneerCyton5Dof(task=task, convention=other,
                                                      wheel_level=wheel_level))

    @property
    def wheel_level(self) -> bool:
        """Whether the model has the wheel angles as coordinates (see the module docstring)."""
        return self._wheel_level

    @property
    def wheels(self) -> DifferentialDriveWheels:
        """The driven wheels' data (radius, track, limits; see :data:`PIONEER_WHEELS`)."""
        left = PIONEER_WHEELS[0]
        return DifferentialDriveWheels(
            left_joint=PIONEER_WHEEL_JOINTS[0], right_joint=PIONEER_WHEEL_JOINTS[1],
            radius=WHEEL_RADIUS, track=WHEEL_TRACK, reference_offset=0.0,
            axle_height=WHEEL_RADIUS, p_RA=(0.0, 0.0, WHEEL_RADIUS),
            effort_limit=left.effort_limit, velocity_limit=left.velocity_limit)

    @property
    def wheel_joints(self) -> tuple[str, str]:
        return PIONEER_WHEEL_JOINTS

    @property
    def wheel_level_urdf(self) -> str:
        """The wheel-level description's URDF text (:func:`PioneerWheelLevelUrdf`)."""
        if self._wheel_urdf is None:
            raise ValueError("the base-level Pioneer has no wheel-level description; use "
                             "PioneerCyton5Dof(wheel_level=True)")
        return self._wheel_urdf

    @property
    def payload(self) -> float:
        """The mass [kg] held at the end effector (wheel level; 0 by default)."""
        return self._payload

    def Description(self) -> UrdfDescription:
        """The description as read: the URDF file, or at the wheel level the text of
        :attr:`wheel_level_urdf` (whose wheel joints carry the wheels' limits)."""
        if not self._wheel_level:
            return super().Description()
        from mm_drake.codegen import Cached
        from mm_drake.description.read import UrdfDescriptionFromString

        return Cached(self, "wheel_level_description", lambda: UrdfDescriptionFromString(
            self.wheel_level_urdf, base_directory=PIONEER_CYTON_5DOF_URDF.parent,
            name=f"the wheel-level description of {PIONEER_CYTON_5DOF_URDF.name}"))

    def FreeBaseDescription(self) -> tuple[str, str]:
        """The wheel-level description without the floor coordinates: the links ``world``,
        ``base_x``, ``base_y`` and the joints ``base_x``, ``base_y``, ``base_yaw`` removed, so
        ``base_link`` is the root (a free body in a plant)."""
        if not self._wheel_level:
            return super().FreeBaseDescription()
        return WithoutElements(self.wheel_level_urdf, joints=PIONEER_CYTON_5DOF_JOINT_NAMES[:3],
                               links=("world", "base_x", "base_y")), "base_link"

    def AddToPlant(self, plant: MultibodyPlant) -> ModelInstanceIndex:
        """The base-level robot from its URDF file; the wheel-level one from
        :attr:`wheel_level_urdf` (each link's mass checked to be the text's)."""
        if not self._wheel_level:
            return super().AddToPlant(plant)
        from pydrake.multibody.parsing import Parser

        text = self.wheel_level_urdf
        where = f"the wheel-level description of {PIONEER_CYTON_5DOF_URDF.name}"
        masses = ValidateUrdfStringMassProperties(text, where)
        (instance,) = Parser(plant).AddModelsFromString(text, "urdf")
        ValidateParsedMasses(plant, instance, masses, where)
        return instance
