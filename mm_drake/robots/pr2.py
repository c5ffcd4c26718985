"""Willow Garage's PR2 from its URDF as published: an omnidirectional base, the torso lift and
the right arm (7 DOF).

The description is ``pr2.urdf`` of the example-robot-data package (``pr2_description``),
loaded as it comes; built by :func:`~mm_drake.robots.from_urdf.FromUrdf`:

- base: omnidirectional. The PR2 drives on four powered casters, each steered and driven, so
  its base moves in any planar direction and turns at once; in this file the casters'
  rotation and wheel joints are ``fixed`` (``base_link``, 116 kg, and its casters are one rigid
  body), so there are no wheel joints to name; their wheels are meshes without collision
  geometry, so the base's support polygon is not found (``robot.Support()`` is None). The
  root link ``base_footprint`` is on the floor below the base's centre.
- chain: ``torso_lift_joint`` (prismatic, 0-0.31 m) and the right arm ``r_shoulder_pan_joint``
  … ``r_wrist_roll_joint``; the end effector E is ``r_gripper_tool_frame`` (between the
  fingertips). q = (x, y, φ, torso, 7 arm joints) (n = 11), η = (v_x, v_y, φ̇ in the base frame,
  the joint rates) (m = 11), no constraint (k = 0), task ``"pose_so3"`` (p = 6) by default.
- welded off the chain at 0: the head (``head_pan_joint``, ``head_tilt_joint``), the tilting
  laser, the left arm (stretched forward, the file's zero configuration) and both grippers (their
  finger joints and the mimic joints that follow them).
- repaired: the head's ``sensor_mount_link`` (0.05 kg) and ``double_stereo_link`` (0.1 kg) give
  the principal moments 0.001, 0.001, 0.01 kg m², against the triangle inequality (no body has
  them; the second is 0.008 kg m² short). They are welded off the chain, so they are point masses
  here (their mass and centre of mass kept, their rotational inertia 0: at most 0.01 kg m² out
  of the torso's composite inertia), named in ``point_mass_links`` so that loading gives no
  warning. ``FromUrdf`` on the bare file does the same by its default ``inertia_repair`` and
  says so in a warning.
- the file's transmissions (mechanical reductions, the casters' transmissions on fixed joints)
  and its links' ``type`` attributes are what Drake ignores: removed from the text Drake parses
  (``robot.removed_elements``).
- not modelled: the arms' passive spring counterbalance, which carries most of the arm's
  weight on the real robot: with the arm stretched out (q = 0) gravity alone loads
  ``r_shoulder_lift_joint`` with 52 N m, beyond its ``<limit effort>`` of 30 N m.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mm_drake.robots.from_urdf import FromUrdf, UrdfRobot

if TYPE_CHECKING:
    from mm_drake.kinematics.tasks import TaskPosture

__all__ = [
    "PR2_ARM_JOINTS",
    "PR2_END_EFFECTOR",
    "PR2_POINT_MASS_LINKS",
    "PR2_URDF_URI",
    "Pr2",
]

#: The URDF, in the example-robot-data package.
PR2_URDF_URI = "package://example-robot-data/robots/pr2_description/urdf/pr2.urdf"
PR2_END_EFFECTOR = "r_gripper_tool_frame"
#: The chain's joints, in the order of q after (x, y, φ).
PR2_ARM_JOINTS = ("torso_lift_joint", "r_shoulder_pan_joint", "r_shoulder_lift_joint",
                  "r_upper_arm_roll_joint", "r_elbow_flex_joint", "r_forearm_roll_joint",
                  "r_wrist_flex_joint", "r_wrist_roll_joint")
#: The two head links whose published inertia no body can have (see the module docstring).
PR2_POINT_MASS_LINKS = ("sensor_mount_link", "double_stereo_link")


def Pr2(task: str | TaskPosture = "pose_so3") -> UrdfRobot:
    """The PR2 as a mobile manipulator: the torso and right arm on an omnidirectional base (see
    the module docstring).

    Args:
        task: the task posture (default ``"pose_so3"``: position and orientation of
            ``r_gripper_tool_frame``, the orientation error on SO(3)).
    """
    return FromUrdf(PR2_URDF_URI, base="omnidirectional", end_effector=PR2_END_EFFECTOR,
                    task=task, name="PR2", point_mass_links=PR2_POINT_MASS_LINKS)
