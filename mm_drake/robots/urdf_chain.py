"""The kinematic chain of a URDF description: :func:`ChainToJointChain` makes the
``JointChain`` of a path's moving joints (fixed and locked joints folded into the next joint's
X_PJ and into the tool transform), the chain ``FromUrdf`` builds its model from. The
description itself is read and edited in :mod:`mm_drake.description`."""

from __future__ import annotations

from typing import TYPE_CHECKING

from pydrake.math import RigidTransform

from mm_drake.description.tree import (
    CheckAngleSnap,
    CheckLockedJoints,
    JointDescription,
    JointPath,
    SnapAngles,
    Transform,
    UrdfDescription,
)
from mm_drake.kinematics.joint_chain import ChainJoint, JointChain

if TYPE_CHECKING:
    from collections.abc import Iterable, Mapping, Sequence

    import numpy.typing as npt

__all__ = ["ChainToJointChain"]


def ChainToJointChain(description: UrdfDescription, path: str | Iterable[str | JointDescription],
                      locked_joints: Mapping[str, float] | None = None,
                      base_joints: Sequence[ChainJoint] = (),
                      X_W0: RigidTransform | npt.ArrayLike | None = None,
                      angle_snap: float = 0.0) -> tuple[JointChain, tuple[str, ...]]:
    """A ``JointChain`` of the path's moving joints, and their names (the chain's joint
    names).

    Args:
        description: the URDF.
        path: ``ChainPath``'s result, joint names from the root link, or an end-effector link.
        locked_joints: name → value of joints held at a value: on the path they are folded
            into the next X_PJ like fixed joints (revolute/continuous: origin · Rot(axis,
            value); prismatic: origin · Trans(axis · value)). Joints off the path do not move
            the chain; they are checked and otherwise ignored here (``WeldedUrdfString`` welds
            them for the dynamics).
        base_joints: joints put before the URDF's (e.g. ``PlanarBaseJoints()``); their last
            child frame is the root link's frame.
        X_W0: the chain's base transform (default identity).
        angle_snap: if > 0 (at most 1e-6 rad), origin roll/pitch/yaw angles within this of a
            multiple of π/2 become that multiple. Files often write π/2 with 11 digits
            (1.57079632679, 4.9e-12 off), which leaves 4.9e-12 entries in X_PJ instead of exact
            zeros and so terms in a symbolic model; snapping moves frames by about angle_snap
            times the lengths involved, so the chain then differs from the file (and from
            Drake's plant of it) by that much.

    Fixed joints fold into the next moving joint's X_PJ and, after the last one, into the tool
    transform X_nE, so E is the end link's frame. ``continuous`` joints become revolute.
    """
    joints = JointPath(description, path)
    locked = CheckLockedJoints(description, locked_joints)
    CheckAngleSnap(angle_snap)
    chain_joints = list(base_joints)
    X = RigidTransform()
    for joint in joints:
        X = X.multiply(Transform(joint.xyz, SnapAngles(joint.rpy, angle_snap)))
        if joint.type == "fixed":
            continue
        if joint.name in locked:
            X = X.multiply(joint.MotionTransform(locked[joint.name]))
            continue
        kind = "prismatic" if joint.type == "prismatic" else "revolute"
        chain_joints.append(ChainJoint(joint.name, kind, X, joint.unit_axis))
        X = RigidTransform()
    if len(chain_joints) == len(tuple(base_joints)):
        raise ValueError(f"the chain from {description.root_link!r} to {joints[-1].child!r} "
                         "has no moving joint (all are fixed or locked)")
    chain = JointChain(chain_joints, X_W0=X_W0, X_nE=X)
    return chain, chain.joint_names()
