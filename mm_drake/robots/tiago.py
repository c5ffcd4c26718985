"""PAL Robotics' TIAGo (no hand) from its URDF: a differential-drive base, a torso lift and a
7-DOF arm.

The description is ``tiago_no_hand.urdf`` of the example-robot-data package (PyPI
``example-robot-data``). Built by :func:`~mm_drake.robots.from_urdf.FromUrdf`:

- base: a differential drive on ``wheel_left_joint`` / ``wheel_right_joint`` (radius 0.0985 m,
  track 0.4044 m, read from the file); the root link ``base_footprint`` is on the floor at the
  axle midpoint (reference offset 0). The casters are fixed joints in the file; the wheels are
  welded at 0 (rigid parts of the base).
- chain: ``torso_lift_joint`` (prismatic, vertical) and ``arm_1_joint`` … ``arm_7_joint``; the
  end effector E is ``arm_tool_link``. The head (``head_1_joint``, ``head_2_joint``) is locked
  at 0.
- q = (x, y, φ, torso, arm 1-7) (n = 11), η = (v, φ̇, torso and arm rates) (m = 10), task
  ``"pose_so3"`` (p = 6) by default: the tool's position and orientation, the orientation error
  on SO(3) (no gimbal lock; ``"pose"`` is the roll-pitch-yaw variant). m − p = 4 actuator
  directions are redundant; the joints' limits are the URDF's (``robot.position_limits()``),
  which the null-space mode ``"joint_limits"`` keeps (``mm_drake.scenarios.tiago_example``).

Two choices about the file:

- ``angle_snap = 1e-10`` rad: the file writes π/2 as 1.57079632679 (4.9e-12 rad short), which
  leaves entries of ~5e-12 instead of exact zeros in its joint transforms. Snapping joint-origin
  angles within 1e-10 of a multiple of π/2 to it, in the kinematic model and in Drake's plant
  alike (so the two still agree to round-off), moves frames by less than 1e-11 m and makes the
  generated task kinematics about a quarter shorter (no products with near-zero constants).
  ``Tiago(angle_snap=0.0)`` keeps the file's numbers.
- The two antenna links (``base_antenna_left_link``, ``base_antenna_right_link``, 1 mg each,
  fixed to the base) give an inertia no body can have (a negative principal moment); they are
  point masses here (their mass kept, their rotational inertia zero).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mm_drake.robots.from_urdf import FromUrdf, UrdfRobot

if TYPE_CHECKING:
    from mm_drake.kinematics.tasks import TaskPosture

__all__ = [
    "TIAGO_ANGLE_SNAP",
    "TIAGO_ARM_JOINTS",
    "TIAGO_END_EFFECTOR",
    "TIAGO_LOCKED_JOINTS",
    "TIAGO_URDF_URI",
    "TIAGO_WHEEL_JOINTS",
    "Tiago",
]

#: The URDF, in the example-robot-data package.
TIAGO_URDF_URI = "package://example-robot-data/robots/tiago_description/robots/tiago_no_hand.urdf"
TIAGO_END_EFFECTOR = "arm_tool_link"
TIAGO_WHEEL_JOINTS = ("wheel_left_joint", "wheel_right_joint")
TIAGO_LOCKED_JOINTS = {"head_1_joint": 0.0, "head_2_joint": 0.0}
#: The chain's joints, in the order of q after (x, y, φ).
TIAGO_ARM_JOINTS = ("torso_lift_joint",) + tuple(f"arm_{i}_joint" for i in range(1, 8))
TIAGO_POINT_MASS_LINKS = ("base_antenna_left_link", "base_antenna_right_link")
TIAGO_ANGLE_SNAP = 1e-10


def Tiago(task: str | TaskPosture = "pose_so3", *, angle_snap: float = TIAGO_ANGLE_SNAP,
          wheel_level: bool = False) -> UrdfRobot:
    """PAL's TIAGo (no hand) as a mobile manipulator (see the module docstring).

    Args:
        task: the task posture (default ``"pose_so3"``: position and orientation of
            ``arm_tool_link``, the orientation error on SO(3)).
        angle_snap: see the module docstring (0 keeps the file's angles).
        wheel_level: the wheel-level model (``mm_drake.kinematics.wheel_base``): q = (x, y, φ,
            torso, arm 1-7, wheel_left_joint, wheel_right_joint) (n = 13), η = (the two wheel
            rates, torso and arm rates) (m = 10), τ = (the wheel motor torques, torso and arm
            efforts), k = 3.
            The wheels' data come from the file: radius 0.0985 m (their collision cylinders),
            track 0.4044 m (the joints' origins), limits 6 N m and 10.15 rad/s (their
            ``<limit>``).
    """
    return FromUrdf(TIAGO_URDF_URI, base="differential_drive", end_effector=TIAGO_END_EFFECTOR,
                    task=task, locked_joints=TIAGO_LOCKED_JOINTS, wheel_joints=TIAGO_WHEEL_JOINTS,
                    name="TIAGo (wheel level)" if wheel_level else "TIAGo",
                    angle_snap=angle_snap, point_mass_links=TIAGO_POINT_MASS_LINKS,
                    wheel_level=wheel_level)
