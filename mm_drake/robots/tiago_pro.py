"""PAL Robotics' TIAGo Pro from its URDF as published: an omnidirectional base with four mecanum
wheels, the torso lift and the right arm (7 DOF).

The description is ``tiago_pro.urdf`` of the example-robot-data package
(``tiago_pro_description``); built by :func:`~mm_drake.robots.from_urdf.FromUrdf`:

- base: omnidirectional: four mecanum wheels (``wheel_front_left_joint``,
  ``wheel_front_right_joint``, ``wheel_rear_left_joint``, ``wheel_rear_right_joint``: named as
  the base's wheel joints, checked and welded at 0, rigid parts of the base; their rollers are
  not in the file), each on a suspension link that is fixed in the file. The root link
  ``base_footprint`` is on the floor below the base's centre; the wheels' collision cylinders
  (radius 0.0762 m) touch the floor at the base's four corners.
- chain: ``torso_lift_joint`` (prismatic, 0-0.35 m) and the right arm ``arm_right_1_joint`` …
  ``arm_right_7_joint``; the end effector E is ``arm_right_tool_link`` (the flange the gripper
  is fixed to). q = (x, y, φ, torso, 7 arm joints) (n = 11), η = (v_x, v_y, φ̇ in the base
  frame, the joint rates) (m = 11), no constraint (k = 0), task ``"pose_so3"`` (p = 6) by
  default.
- welded off the chain at 0: the head (``head_1_joint``, ``head_2_joint``), the left arm and
  both grippers (each gripper's finger joint and the five mimic joints that follow it).
- repaired: nothing (every inertia of the file is physical).
- ``angle_snap = 1e-10`` rad: the file writes π/2 as 1.5707963267949 or 1.57079632679489 in the
  arm's joint origins (within 4e-14 of π/2); snapped in the model and in Drake's plant alike,
  as for TIAGo. Origins written 1.5708 or 3.14 (3.7e-6 and 1.6e-3 rad off) are kept as
  written.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mm_drake.robots.from_urdf import FromUrdf, UrdfRobot

if TYPE_CHECKING:
    from mm_drake.kinematics.tasks import TaskPosture

__all__ = [
    "TIAGO_PRO_ARM_JOINTS",
    "TIAGO_PRO_END_EFFECTOR",
    "TIAGO_PRO_URDF_URI",
    "TIAGO_PRO_WHEEL_JOINTS",
    "TiagoPro",
]

#: The URDF, in the example-robot-data package.
TIAGO_PRO_URDF_URI = \
    "package://example-robot-data/robots/tiago_pro_description/robots/tiago_pro.urdf"
TIAGO_PRO_END_EFFECTOR = "arm_right_tool_link"
TIAGO_PRO_WHEEL_JOINTS = ("wheel_front_left_joint", "wheel_front_right_joint",
                          "wheel_rear_left_joint", "wheel_rear_right_joint")
#: The chain's joints, in the order of q after (x, y, φ).
TIAGO_PRO_ARM_JOINTS = ("torso_lift_joint",) + tuple(f"arm_right_{i}_joint" for i in range(1, 8))
TIAGO_PRO_ANGLE_SNAP = 1e-10


def TiagoPro(task: str | TaskPosture = "pose_so3", *,
             angle_snap: float = TIAGO_PRO_ANGLE_SNAP) -> UrdfRobot:
    """The TIAGo Pro as a mobile manipulator: the torso and right arm on its omnidirectional
    base (see the module docstring).

    Args:
        task: the task posture (default ``"pose_so3"``: position and orientation of
            ``arm_right_tool_link``, the orientation error on SO(3)).
        angle_snap: see the module docstring (0 keeps the file's angles).
    """
    return FromUrdf(TIAGO_PRO_URDF_URI, base="omnidirectional",
                    end_effector=TIAGO_PRO_END_EFFECTOR, task=task,
                    wheel_joints=TIAGO_PRO_WHEEL_JOINTS, name="TIAGo Pro",
                    angle_snap=angle_snap)
