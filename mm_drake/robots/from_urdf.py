"""Any wheeled mobile manipulator from its URDF: :func:`FromUrdf` and the :class:`UrdfRobot` it
makes.

The URDF's root link R becomes the wheeled base. The kinematic model's q starts with the planar
pose (x, y, φ) of R in the world (``PlanarBaseJoints``: X_WR = Trans(x, y, 0) · Rz(φ), so R's
origin is on the floor, z = 0, as a URDF's ``base_footprint`` is), then the moving joints of the
chain from R to the end-effector link E, named by their URDF names: position names
``x, y, phi, <joint>, ...``. Every other joint (the wheels, casters, head, grippers, sensors,
mimic joints off the chain) and every joint in ``locked_joints`` is welded at its value (0 unless
locked), so its links ride on the link it hangs from and their inertia counts there. The wheels,
welded at 0, are rigid parts of the base: the base-level model has no wheel spin (the wheels'
inertia about their axles is left out of D(q)).

For Drake, the welded URDF text (:func:`~mm_drake.description.edit.WeldedUrdfString`) is
parsed into the plant and R is attached to the world by a Drake ``PlanarJoint`` from the world
frame to R's body frame: its positions (x, y, θ) are R's origin in the world's x-y plane and
its turn about the world's z, its velocities their time derivatives in the world frame
(q̇ = v), the same X_WR as the model's first three joints. So the plant's coordinates are the
planar joint's three and the chain's joints, which :meth:`Robot.PlantPositionOrder` maps to
the model's q by name.

Collision meshes Drake cannot use (.stl, .dae) are dropped (mm_drake uses no contact), so the
plant can be registered with a SceneGraph (visualization); visuals are kept. What Drake's parser
ignores, and would warn about at every plant made, is removed from the text and counted
(:func:`~mm_drake.description.edit.WithoutWhatDrakeIgnores`: safety controllers, calibrations,
joint friction, links' ``type`` attributes, mechanical reductions, transmissions Drake skips;
``UrdfRobot.removed_elements``). A joint's ``damping`` stays in the text; mm_drake's dynamics
(D, C q̇ and g of eq. 7) do not use it.

A description as published loads in one step: the non-physical inertias of bodies welded off
the chain are repaired by ``inertia_repair`` (default ``"point_mass"``,
:mod:`mm_drake.robots.repairs`), every repair listed in one :class:`RobotDescriptionWarning`;
a chain body's is refused. What the description says that the base-level model does not — a
differential drive with wheels off its axle, a centre of mass outside the support polygon of
the wheels and casters, a driven wheel off the floor (:mod:`mm_drake.robots.stance`) — is a
:class:`RobotDescriptionWarning` too. A bare fixed-base arm is refused with a pointer to
:func:`~mm_drake.robots.mount.MountArm`. ``end_effector_offset`` puts E at a fixed pose from the
end-effector link (a tool's centre point). :meth:`Robot.Summary` says what was built.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
import warnings
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import PlanarJoint

from mm_drake.codegen import Cached
from mm_drake.description.edit import (
    WeldedUrdfString,
    WeldedValues,
    WithFixedFrame,
    WithoutWhatDrakeIgnores,
)
from mm_drake.description.packages import ResolveUrdfPath
from mm_drake.description.read import ReadUrdfDescription
from mm_drake.description.tree import ChainPath, UrdfDescription
from mm_drake.description.wheels import (
    DifferentialDriveWheels,
    ReadDifferentialDriveWheels,
    WheelJoint,
)
from mm_drake.dynamics.mass_properties import (
    ValidateParsedMasses,
    ValidateUrdfStringMassProperties,
)
from mm_drake.dynamics.multibody import MultibodyDynamics
from mm_drake.kinematics.bases import (
    CarLikeBase,
    DifferentialDriveBase,
    OmnidirectionalBase,
    WheeledBase,
)
from mm_drake.kinematics.joint_chain import PlanarBaseJoints
from mm_drake.kinematics.model import MobileManipulatorModel
from mm_drake.kinematics.wheel_base import ActuatedJointsInputMatrix, DifferentialDriveWheelBase
from mm_drake.robots.meshes import MeshcatVisualUrdf
from mm_drake.robots.repairs import (
    INERTIA_REPAIRS,
    InertiaRepair,
    RepairInertias,
)
from mm_drake.robots.robot import Robot
from mm_drake.robots.stance import CONTACT_TOLERANCE
from mm_drake.robots.urdf_chain import ChainToJointChain

if TYPE_CHECKING:
    from pydrake.multibody.plant import MultibodyPlant_
    from pydrake.multibody.tree import ModelInstanceIndex

    from mm_drake.dynamics.reduced import InputMatrixSpec
    from mm_drake.kinematics.tasks import TaskPosture
    from mm_drake.robots.stance import SupportPolygon


__all__ = ["BASE_KINDS", "FromUrdf", "RobotDescriptionWarning", "UrdfRobot"]

#: The base kinds ``FromUrdf`` builds by name.
DIFFERENTIAL_DRIVE = "differential_drive"
OMNIDIRECTIONAL = "omnidirectional"
CAR_LIKE = "car_like"
BASE_KINDS = (DIFFERENTIAL_DRIVE, OMNIDIRECTIONAL, CAR_LIKE)

#: The model's names of the base pose coordinates.
BASE_POSITION_NAMES = ("x", "y", "phi")


class RobotDescriptionWarning(UserWarning):
    """A robot's description was changed to load (an inertia repaired) or describes something
    the model does not (a skid-steering wheel on a differential drive, a centre of mass outside
    the support polygon). The robot loads; the warning says what to look at."""


class UrdfRobot(Robot):
    """A :class:`Robot` built from a URDF by :func:`FromUrdf`: its plant is the welded URDF text
    with the root link on a Drake ``PlanarJoint``.

    Beyond :class:`Robot`: ``description`` (the URDF as read), ``welded_urdf`` (the text Drake
    parses), ``welded_joints`` (name → value), ``root_link``, ``planar_joint_name``, ``wheels``
    (a differential drive's wheel data, or None), ``wheel_joints``, ``angle_snap``.
    """

    def __init__(self, model: MobileManipulatorModel, description: UrdfDescription, *,
                 end_effector: str, welded_urdf: str, welded_joints: dict, masses: dict,
                 planar_joint_name: str, arm_joint_names: Sequence[str],
                 wheels: DifferentialDriveWheels | None = None, wheel_joints: Sequence[str] = (),
                 angle_snap: float = 0.0, name: str | None = None,
                 package_paths: Mapping[str, str | os.PathLike[str]] | None = None,
                 extra_joint_names: Sequence[str] = (),
                 input_matrix: InputMatrixSpec | None = None) -> None:
        self._description = description
        self._welded_urdf = welded_urdf
        self._welded_joints = dict(welded_joints)
        self._masses = dict(masses)
        self._planar_joint_name = planar_joint_name
        self._wheels = wheels
        self._wheel_joints = tuple(wheel_joints)
        self._angle_snap = float(angle_snap)
        self._extra_joint_names = tuple(extra_joint_names)
        self._has_extra_coordinates = model.num_positions() != \
            3 + len(arm_joint_names) + len(self._extra_joint_names)
        plant_positions = tuple(f"{planar_joint_name}_{s}" for s in ("x", "y", "theta"))
        plant_positions += tuple(arm_joint_names) + self._extra_joint_names
        super().__init__(model, description.path, end_effector=end_effector,
                         plant_positions=plant_positions, name=name,
                         package_paths=package_paths, input_matrix=input_matrix)

    # ---- description ---------------------------------------------------------------------
    @property
    def description(self) -> UrdfDescription:
        """The URDF as read (links, joints, inertias, geometry)."""
        return self._description

    @property
    def welded_urdf(self) -> str:
        """The URDF text Drake parses: joints off the chain and locked ones welded."""
        return self._welded_urdf

    @property
    def welded_joints(self) -> dict:
        """The joints welded in :attr:`welded_urdf`, name → value (None: a floating or planar
        joint welded at its origin)."""
        return dict(self._welded_joints)

    def Description(self) -> UrdfDescription:
        """The URDF as read (see :attr:`description`)."""
        return self._description

    @property
    def root_link(self) -> str:
        return self._description.root_link

    @property
    def planar_joint_name(self) -> str:
        """The name of the Drake ``PlanarJoint`` that carries the root link."""
        return self._planar_joint_name

    @property
    def wheels(self) -> DifferentialDriveWheels | None:
        """A differential drive's wheel data (radius, track, reference offset, ...) as read from
        its wheel joints with the given overrides; None for other bases or without wheel
        joints."""
        return self._wheels

    @property
    def wheel_joints(self) -> tuple[str, ...]:
        return self._wheel_joints

    @property
    def wheel_level(self) -> bool:
        """Whether the model has the wheel angles as coordinates (its base is a
        ``DifferentialDriveWheelBase``; the wheel joints move in :attr:`welded_urdf`)."""
        return bool(self._extra_joint_names) and self._extra_joint_names == self._wheel_joints

    @property
    def angle_snap(self) -> float:
        return self._angle_snap

    # ---- what FromUrdf did ---------------------------------------------------------------
    def _SetProvenance(self, *, locked_joints, repaired_inertias, removed_elements,
                       end_effector_link, end_effector_offset, point_mass_links) -> None:
        self._locked_joints = dict(locked_joints)
        self._repaired_inertias = tuple(repaired_inertias)
        self._removed_elements = dict(removed_elements)
        self._end_effector_link = end_effector_link
        self._end_effector_offset = end_effector_offset
        self._point_mass_links = tuple(point_mass_links)

    def _Warn(self, message: str) -> None:
        self._description_warnings = self.description_warnings + (message,)
        warnings.warn(message, RobotDescriptionWarning, stacklevel=3)

    @property
    def locked_joints(self) -> dict:
        """The joints locked by ``FromUrdf(locked_joints=...)``, name → value (rad or m)."""
        return dict(self.__dict__.get("_locked_joints", {}))

    @property
    def point_mass_links(self) -> tuple[str, ...]:
        """The links named in ``point_mass_links``: point masses by the user's choice."""
        return self.__dict__.get("_point_mass_links", ())

    @property
    def repaired_inertias(self) -> tuple[InertiaRepair, ...]:
        """The welded links whose non-physical inertia ``inertia_repair`` repaired
        (:mod:`mm_drake.robots.repairs`), each with the file's principal moments and the new
        ones."""
        return self.__dict__.get("_repaired_inertias", ())

    @property
    def removed_elements(self) -> dict:
        """What was removed from the text Drake parses because Drake's parser ignores it (with
        a warning per item): kind → count
        (``mm_drake.description.edit.WithoutWhatDrakeIgnores``)."""
        return dict(self.__dict__.get("_removed_elements", {}))

    @property
    def end_effector_link(self) -> str:
        """The URDF link the end effector is on (E itself, unless ``end_effector_offset``)."""
        return self.__dict__.get("_end_effector_link", self.end_effector)

    @property
    def end_effector_offset(self) -> RigidTransform | None:
        """X_LE of ``FromUrdf(end_effector_offset=...)`` (None: E is the link's frame)."""
        return self.__dict__.get("_end_effector_offset")

    @property
    def description_warnings(self) -> tuple[str, ...]:
        """The :class:`RobotDescriptionWarning` messages given when the robot was built."""
        return self.__dict__.get("_description_warnings", ())

    def Support(self) -> SupportPolygon | None:
        """Where the base stands at its home configuration (a
        :class:`~mm_drake.robots.stance.SupportPolygon`: the ground contacts, their polygon, the
        centre of mass and its margin), or None where the description gives no round wheel or
        caster geometry (:func:`~mm_drake.robots.stance.BaseSupport`). Built once."""
        from mm_drake.robots.stance import BaseSupport

        return Cached(self, "support", lambda: BaseSupport(self))

    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), each of shape (n,): the limits of q read from the URDF: each chain
        joint's ``<limit lower upper>`` (±inf for a continuous joint or where the file gives
        none), ±inf for the base pose (x, y, φ), and the base's own for its coordinates outside
        the chain (``MobileManipulatorModel.position_limits``). New arrays."""
        model = self.model
        lower, upper = model.position_limits()
        for i, name in enumerate(model.position_names()[3:model.chain.num_joints()], start=3):
            joint = self._description.joints[name]
            limits = joint.limits
            if joint.type == "continuous" or limits is None:
                continue
            if limits.lower is not None:
                lower[i] = max(lower[i], limits.lower)
            if limits.upper is not None:
                upper[i] = min(upper[i], limits.upper)
        return lower, upper

    def __repr__(self):
        return (f"UrdfRobot({self.name!r}, {self.model!r}, urdf={self.urdf_path.name!r}, "
                f"end_effector={self.end_effector!r})")

    # ---- the description in Drake ---------------------------------------------------------
    def AddToPlant(self, plant: MultibodyPlant) -> ModelInstanceIndex:
        """Adds the welded URDF to a plant that is not finalized and attaches the root link to
        the world by a ``PlanarJoint``; returns the model instance. Each link's mass is checked
        to be the file's (Drake's parser replaces an inertia it cannot use with a warning). If
        the plant is registered with a SceneGraph, STL visuals are given as OBJ copies, which
        Meshcat can draw (:mod:`mm_drake.robots.meshes`)."""
        parser = Parser(plant)
        where = self._description.Where()
        text = self._welded_urdf
        if plant.geometry_source_is_registered():
            # Geometry goes to a SceneGraph (e.g. for Meshcat, which draws no STL).
            text = Cached(self, "meshcat_visual_urdf", lambda: MeshcatVisualUrdf(text))
        try:
            instances = parser.AddModelsFromString(text, "urdf")
        except (RuntimeError, ValueError) as err:
            raise ValueError(f"Drake could not parse the welded URDF of {where}: {err}") from err
        if len(instances) != 1:
            raise ValueError(f"the URDF {where} holds {len(instances)} models; expected one robot")
        instance = instances[0]
        ValidateParsedMasses(plant, instance, self._masses, where)
        root = plant.GetBodyByName(self._description.root_link, instance)
        plant.AddJoint(PlanarJoint(self._planar_joint_name, plant.world_frame(),
                                   root.body_frame()))
        return instance

    def FreeBaseDescription(self) -> tuple[str, str]:
        """(:attr:`welded_urdf`, :attr:`root_link`): the text has no base joint (the planar
        joint is added by :meth:`AddToPlant`), so its root link is a free body."""
        return self._welded_urdf, self._description.root_link

    @property
    def has_dynamics(self) -> bool:
        """False for a base whose coordinates the URDF has no joint for (a car-like base's
        steering angle): its kinematics work, its dynamics are refused."""
        return not self._has_extra_coordinates

    def _RefuseExtraCoordinates(self):
        if self._has_extra_coordinates:
            base = self.model.base
            extra = list(base.extra_position_names())
            raise ValueError(
                f"robot {self.name!r}: the base {base.description()} has coordinates {extra} "
                "that are no joint of the URDF (a car-like base's steering angle has no body, "
                "joint or inertia in the plant), so its dynamics cannot be taken from the URDF; "
                "its kinematics (robot.model) work")

    def PlantPositionOrder(self, plant: MultibodyPlant_) -> list[int]:
        self._RefuseExtraCoordinates()
        return super().PlantPositionOrder(plant)

    def _BuildMultibodyDynamics(self) -> MultibodyDynamics:
        self._RefuseExtraCoordinates()
        return super()._BuildMultibodyDynamics()


# ---- FromUrdf --------------------------------------------------------------------------------
def _OptionalLength(name, value, positive=True):
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or \
            not math.isfinite(float(value)) or (positive and value <= 0.0):
        expected = "a finite length > 0 m" if positive else "a finite distance in m"
        raise ValueError(f"{name} must be {expected}; got {value!r}")
    return float(value)


def _WheelJointNames(description, wheel_joints, on_path, base_kind):
    if wheel_joints is None:
        return ()
    if isinstance(wheel_joints, str):
        raise ValueError(f"wheel_joints must be a sequence of joint names; got the string "
                         f"{wheel_joints!r}")
    names = tuple(wheel_joints)
    for name in names:
        WheelJoint(description, name)
        if name in on_path:
            raise ValueError(f"wheel joint {name!r} is on the chain to the end effector; a "
                             "wheel hangs from the base, off the chain")
    if len(set(names)) != len(names):
        raise ValueError(f"wheel_joints names a joint twice: {list(names)}")
    if base_kind == DIFFERENTIAL_DRIVE and len(names) != 2:
        raise ValueError(f"a differential drive has two driven wheel joints (left, right); got "
                         f"wheel_joints={list(names)}")
    return names


def _MakeBase(base, description, wheel_joints, wheel_radius, track, reference_offset,
              wheelbase):
    """(WheeledBase, DifferentialDriveWheels or None)."""
    radius = _OptionalLength("wheel_radius", wheel_radius)
    track = _OptionalLength("track", track)
    offset = _OptionalLength("reference_offset", reference_offset, positive=False)
    wheelbase = _OptionalLength("wheelbase", wheelbase)
    if isinstance(base, WheeledBase):
        kind = DIFFERENTIAL_DRIVE if isinstance(base, DifferentialDriveBase) else None
        if offset is not None:
            raise ValueError("reference_offset is given by the base object "
                             f"{base.description()}; do not pass it as well")
        if wheelbase is not None:
            raise ValueError(f"wheelbase is given by the base object {base.description()}; do "
                             "not pass it as well")
    elif isinstance(base, str) and base in BASE_KINDS:
        kind = base
    else:
        raise ValueError(f"base must be one of {list(BASE_KINDS)} or a WheeledBase; got "
                         f"{base!r}")
    if kind != DIFFERENTIAL_DRIVE:
        given = [n for n, v in (("wheel_radius", radius), ("track", track),
                                ("reference_offset", offset)) if v is not None]
        if given:
            what = base.description() if isinstance(base, WheeledBase) else repr(base)
            raise ValueError(f"{', '.join(given)} describe a differential drive's wheels; the "
                             f"base {what} has none")
    if kind == CAR_LIKE:
        if wheelbase is None:
            raise ValueError("a car_like base needs wheelbase= (the distance from the rear "
                             "axle, where the root link's origin is, to the front axle, in m); "
                             "or pass a CarLikeBase")
        return CarLikeBase(wheelbase), None
    if wheelbase is not None:
        raise ValueError(f"wheelbase is a car-like base's; the base {base!r} has none")
    if kind == OMNIDIRECTIONAL:
        return OmnidirectionalBase(), None
    if kind is None:
        return base, None
    # A differential drive.
    wheels = None
    if wheel_joints:
        wheels = ReadDifferentialDriveWheels(description, wheel_joints[0], wheel_joints[1],
                                             radius=radius)
        changes = {}
        if track is not None:
            changes["track"] = track
        if offset is not None:
            changes["reference_offset"] = offset
        wheels = dataclasses.replace(wheels, **changes)
        if isinstance(base, DifferentialDriveBase) and \
                abs(base.reference_offset - wheels.reference_offset) > 1e-9:
            raise ValueError(
                f"the base object {base.description()} puts the root link "
                f"{base.reference_offset:g} m ahead of the axle, but the wheel joints "
                f"{list(wheel_joints)} put it {wheels.reference_offset:g} m ahead")
    elif radius is not None or track is not None:
        raise ValueError("wheel_radius and track override what the wheel joints give; pass "
                         "wheel_joints=(left, right) too")
    if isinstance(base, DifferentialDriveBase):
        return base, wheels
    if wheels is not None:
        offset = wheels.reference_offset
    return DifferentialDriveBase(offset or 0.0), wheels


def _PlanarJointName(description) -> str:
    name, k = "planar_base", 1
    while name in description.joints:
        k += 1
        name = f"planar_base_{k}"
    return name


def _RigidGroup(description, link) -> list[str]:
    """``link`` and the links hanging from it through fixed joints (in the file)."""
    out, stack = [], [link]
    while stack:
        current = stack.pop()
        out.append(current)
        stack.extend(j.child for j in description.ChildJoints(current) if j.type == "fixed")
    return out


def _RefuseFixedBaseArm(description, on_path, wheel_joints) -> None:
    """A fixed-base arm given as if it were mobile: its root link is 'world', or it is a bare
    link (nothing welded to it that weighs, no wheel, caster or other moving part off the chain)
    lighter than the arm it carries, and no wheel joints are named."""
    root = description.root_link
    where = description.Where()
    mount = ("mount it on a base first: mm_drake.robots.MountArm(arm_urdf, base_urdf, "
             "parent_link=..., xyz=..., rpy=...) writes one URDF of both that FromUrdf reads "
             "(in a robot file: a [mount] table), e.g. on the differential-drive base "
             "mm_drake.robots.PMB2_BASE_URDF")
    if root == "world":
        raise ValueError(f"the root link of {where} is named 'world', which Drake welds to the "
                         f"world: that URDF describes a fixed-base arm; {mount}")
    if wheel_joints:
        return
    group = _RigidGroup(description, root)
    off_chain = [j for link in group for j in description.ChildJoints(link)
                 if j.type != "fixed" and j.name not in on_path]
    parts = [link for link in group if link != root and description.links[link].mass > 0.0]
    if off_chain or parts:
        return
    base_mass = sum(description.links[link].mass for link in group)
    carried = description.total_mass() - base_mass
    if base_mass < carried:
        raise ValueError(
            f"{where} looks like a fixed-base arm, not a mobile manipulator: its root link "
            f"{root!r} ({base_mass:g} kg) has no wheel, caster or other part and carries "
            f"{carried:g} kg of arm, so the model would drive that one link; {mount}")


def _EndEffectorFrame(description, end_effector, offset, frame):
    """(description, end-effector frame name): with an offset, a frame added to the
    description at ``offset`` from the end-effector link."""
    if offset is None:
        if frame is not None:
            raise ValueError(f"end_effector_frame={frame!r} names the frame of an "
                             "end_effector_offset; pass end_effector_offset= too")
        return description, end_effector
    if not isinstance(offset, RigidTransform):
        raise ValueError(f"end_effector_offset must be a pydrake RigidTransform X_LE (the end "
                         f"effector E in the frame of the link {end_effector!r}); got "
                         f"{offset!r}")
    if not np.all(np.isfinite(offset.GetAsMatrix4())):
        raise ValueError(f"end_effector_offset must be finite; got {offset.GetAsMatrix4()}")
    if end_effector not in description.links:
        ChainPath(description, end_effector)  # raises: the unknown end effector, close names
    name = frame if frame is not None else f"{end_effector}_offset"
    return WithFixedFrame(description, end_effector, name, offset), name


def _BaseWarnings(robot: UrdfRobot, base_kind: str | None) -> list[str]:
    """What the description says that the base-level model does not (see
    :mod:`mm_drake.robots.stance`): a differential drive's wheels off its axle, a support that is
    a line or that the centre of mass is outside, a driven wheel that does not touch the
    floor."""
    from mm_drake.robots.stance import WheelsOffTheAxle

    description, out = robot.description, []
    where = description.Where()
    if base_kind == DIFFERENTIAL_DRIVE:
        chain = set(robot.model.position_names()[3:])
        off = WheelsOffTheAxle(description, robot.wheel_joints, on_path=chain)
        if off:
            places = ", ".join(f"{n} at x = {p[0]:.4g} m" for n, p in off.items())
            axle = (f"the axle of {list(robot.wheel_joints)}" if robot.wheel_joints
                    else "the axle")
            out.append(
                f"{where}: declared a differential drive, but {len(off)} more wheel joint(s) "
                f"turn about axes parallel to {axle} and off it ({places}): as fixed wheels "
                "they would slide sideways whenever the base turns (skid steering), where the "
                "model's no-lateral-slip constraint is wrong. A differential drive rolls on two "
                "coaxial driven wheels and casters that swivel: declare another base (e.g. "
                "omnidirectional for mecanum wheels), or describe the casters' swivel joints")
    support = robot.Support()
    if support is not None:
        links = ", ".join(support.contact_links)
        if support.degenerate:
            out.append(f"{where}: the base's ground contacts ({links}) lie on one line (or in "
                       "one point): they give no support polygon, and the robot would tip over "
                       "(are casters missing from the description?)")
        elif support.margin < 0.0:
            out.append(
                f"{where}: at the home configuration (every joint at 0 or its nearest limit) "
                f"the centre of mass (x, y) = ({support.p_RCm[0]:.4g}, {support.p_RCm[1]:.4g}) "
                f"m is {-support.margin:.3g} m outside the support polygon of the base's ground "
                f"contacts ({links}): the robot would tip over")
        if robot.wheels is not None:
            for joint in robot.wheel_joints:
                link = description.joints[joint].child
                if link not in support.contact_links:
                    out.append(f"{where}: the driven wheel {link!r} (joint {joint!r}) does not "
                               "touch the floor: its lowest point is more than "
                               f"{1000 * CONTACT_TOLERANCE:g} mm above the base's lowest "
                               "contact")
    return out


def FromUrdf(path: str | os.PathLike[str], *, base: str | WheeledBase, end_effector: str,
             task: str | TaskPosture = "pose_so3",
             locked_joints: Mapping[str, float] | None = None,
             wheel_joints: Sequence[str] | None = None,
             package_paths: Mapping[str, str | os.PathLike[str]] | None = None,
             name: str | None = None,
             wheel_radius: float | None = None, track: float | None = None,
             reference_offset: float | None = None, wheelbase: float | None = None,
             angle_snap: float = 0.0, point_mass_links: Iterable[str] = (),
             wheel_level: bool = False, inertia_repair: str = INERTIA_REPAIRS[0],
             end_effector_offset: RigidTransform | None = None,
             end_effector_frame: str | None = None, limits: str = "default") -> UrdfRobot:
    """A wheeled mobile manipulator from its URDF (see the module docstring for the model).

    Args:
        path: the URDF file, or a ``package://name/...`` URI (resolved with ``package_paths``,
            the environment and installed packages such as ``example-robot-data``).
        base: ``"differential_drive"``, ``"omnidirectional"``, ``"car_like"`` or a
            ``WheeledBase`` (whose first three coordinates are the root link's planar pose).
        end_effector: the link whose frame is the end effector E (or, with
            ``end_effector_offset``, the link E is fixed to).
        task: the task posture (``"pose_so3"``: position and orientation of E, the
            orientation error on SO(3); ``"pose"``: the roll-pitch-yaw variant; or any name
            ``MobileManipulatorModel`` takes, or a ``TaskPosture``).
        locked_joints: joint name → value (rad or m) of joints held fixed: on the chain they are
            folded into the next joint's transform, off the chain welded at that value (every
            other joint off the chain is welded at 0).
        limits: what is done about a locked joint's value outside its ``<limit>``:
            ``"default"`` or ``"error"`` refuse it (``LimitError`` naming the joint, the value
            and the limits), ``"warn"`` accepts it with a ``LimitWarning``, ``"ignore"`` says
            nothing (``mm_drake.robots.limits``).
        wheel_joints: a differential drive's (left, right) driven wheel joints: the wheel
            radius, the track and the root link's offset ahead of the axle are read from them
            (``ReadDifferentialDriveWheels``); for another base, its wheels (checked, welded).
        package_paths: package name → folder for ``package://`` URIs.
        name: the robot's name (default: the URDF's).
        wheel_radius, track, reference_offset: override the differential drive's values read
            from the wheel joints (``reference_offset`` also without wheel joints; default 0).
        wheelbase: a car-like base's distance between its axles (m).
        angle_snap: joint-origin angles within this of a multiple of π/2 become that multiple,
            in the model and in the plant alike (see ``ChainToJointChain``; at most 1e-6 rad).
        point_mass_links: links whose rotational inertia is replaced by zero (point masses), for
            files that give a tiny link an inertia no body can have.
        wheel_level: a differential drive with its wheel joints at the wheel level
            (``mm_drake.kinematics.wheel_base``): q gains the wheel angles (named by the wheel
            joints), η becomes (wheel rates, arm rates), τ (wheel motor torques, arm torques), three
            constraints (no lateral slip, each wheel rolls); the wheel joints move in the plant,
            so their spin inertia is in D(q). Default False: the wheels are welded.
        inertia_repair: what to do with the bodies welded off the chain whose inertia no body
            can have (:mod:`mm_drake.robots.repairs`): ``"point_mass"`` (default: their mass
            and centre of mass kept, their rotational inertia 0), ``"geometry"`` (the inertia
            of their geometry at their mass, as Drake's ``fix_inertia``) or ``"refuse"``. Each
            repair is listed in a :class:`RobotDescriptionWarning` and in
            :attr:`UrdfRobot.repaired_inertias`; a chain body's non-physical inertia is refused
            under every policy.
        end_effector_offset: X_LE, the end effector E in the frame of the link
            ``end_effector`` (e.g. a tool's centre point beyond the flange): E becomes a frame
            of its own, added to the description (a massless link on a fixed joint), in the
            model and in the plant alike.
        end_effector_frame: the name of that frame (default ``<end_effector>_offset``).

    Raises:
        ValueError: naming the file, link or joint: a URDF that does not read (malformed, a
            closed chain, an unresolvable package), a fixed-base arm (its root link 'world', or
            a bare link lighter than the arm on it: mount it with ``MountArm``), an unknown end
            effector, a floating, planar or mimic joint on the chain, wheel joints that are not
            coaxial or not wheels, a bad locked joint, a non-physical inertia that is not
            repaired (checked before Drake parses the text: every such link in one message), a
            task the robot cannot move, or a bad base argument.
    """
    file = ResolveUrdfPath(path, package_paths)
    description = ReadUrdfDescription(file, package_paths=package_paths)
    if inertia_repair not in INERTIA_REPAIRS:
        raise ValueError(f"inertia_repair must be one of {list(INERTIA_REPAIRS)}; got "
                         f"{inertia_repair!r}")
    end_effector_link = end_effector
    point_mass_links = (point_mass_links,) if isinstance(point_mass_links, str) else \
        tuple(point_mass_links)
    description, end_effector = _EndEffectorFrame(description, end_effector,
                                                  end_effector_offset, end_effector_frame)
    chain_path = ChainPath(description, end_effector)
    on_path = {j.name for j in chain_path}
    _RefuseFixedBaseArm(description, on_path, wheel_joints)
    base_kind = base if isinstance(base, str) else (
        DIFFERENTIAL_DRIVE if isinstance(base, DifferentialDriveBase) else None)
    wheels_named = _WheelJointNames(description, wheel_joints, on_path, base_kind)
    wheeled_base, wheels = _MakeBase(base, description, wheels_named, wheel_radius, track,
                                     reference_offset, wheelbase)
    if wheeled_base.num_chain_positions() != 3 or tuple(wheeled_base.pose_indices()) != (0, 1, 2):
        raise ValueError(f"the base {wheeled_base.description()} must own exactly the chain's "
                         "first three coordinates, the root link's planar pose (x, y, φ)")
    locked = dict(locked_joints or {})
    for wheel in wheels_named:
        if wheel in locked:
            raise ValueError(f"wheel joint {wheel!r} is also in locked_joints; wheels are "
                             "welded at 0 in the base-level model")
    from mm_drake.robots.limits import Enforce, HeldJointProblems

    # A locked joint outside its <limit>: refused (limits="default"/"error"), or warned about.
    Enforce(HeldJointProblems(description, locked, what="locked joint"), limits, "start")
    moving = ()
    if wheel_level:
        if wheels is None:
            raise ValueError("wheel_level=True needs a differential drive with its wheel joints "
                             "(base='differential_drive', wheel_joints=(left, right))")
        wheeled_base = DifferentialDriveWheelBase(
            wheels.radius, wheels.track, wheels.reference_offset, wheel_signs=wheels.axis_signs,
            wheel_names=wheels_named)
        moving = wheels_named
    chain, names = ChainToJointChain(description, chain_path, locked,
                                     base_joints=PlanarBaseJoints(BASE_POSITION_NAMES),
                                     angle_snap=angle_snap)
    model = MobileManipulatorModel(chain, wheeled_base, task=task,
                                   name=name or description.name or file.stem)
    where = description.Where()
    text, removed = WithoutWhatDrakeIgnores(WeldedUrdfString(
        description, chain_path, locked, drop_unsupported_collision_meshes=True,
        angle_snap=angle_snap, point_mass_links=point_mass_links, moving_joints=moving))
    text, repairs = RepairInertias(text, description, inertia_repair, where)
    masses = ValidateUrdfStringMassProperties(text, where)
    robot = UrdfRobot(model, description, end_effector=end_effector, welded_urdf=text,
                      welded_joints=WeldedValues(description, chain_path, locked, moving),
                      masses=masses, planar_joint_name=_PlanarJointName(description),
                      arm_joint_names=names[3:], wheels=wheels, wheel_joints=wheels_named,
                      angle_snap=angle_snap, name=model.name, package_paths=package_paths,
                      extra_joint_names=moving,
                      input_matrix=ActuatedJointsInputMatrix(model) if wheel_level else None)
    robot._SetProvenance(locked_joints=locked, repaired_inertias=repairs,
                         removed_elements=removed, end_effector_link=end_effector_link,
                         end_effector_offset=end_effector_offset,
                         point_mass_links=point_mass_links)
    if repairs:
        lines = "; ".join(r.Describe() for r in repairs)
        robot._Warn(f"{where}: repaired the non-physical inertia of {len(repairs)} welded "
                    f"link(s) (inertia_repair={inertia_repair!r}): {lines}. Name them in "
                    "point_mass_links to accept this without a warning, or pass "
                    "inertia_repair='refuse'.")
    for message in _BaseWarnings(robot, base_kind):
        robot._Warn(message)
    return robot
