"""Robots the command-line tests run that are not presets: a composed arm-on-base robot file
(example-robot-data's UR5 on mm_drake's PMB-2 base, through ``[mount]``) and a scene."""

UR5 = "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"

#: The UR5 mounted on the PMB-2's mount_link, its names prefixed (a differential drive with
#: its wheel joints: it has a wheel-level model).
UR5_ON_PMB2 = f"""\
name = "UR5 on PMB-2"
urdf = "package://mm_drake/robots/pmb2_base.urdf"
base = "differential_drive"
end_effector = "ur5_tool0"
wheel_joints = ["wheel_left_joint", "wheel_right_joint"]
angle_snap = 1e-10
[mount]
arm = "{UR5}"
parent_link = "mount_link"
xyz = [0.05, 0.0, 0.0]
prefix = "ur5_"
"""

#: A wall 2 m ahead of the origin, out of every default run's reach.
WALL_SCENE = """\
name = "wall"
[[obstacles]]
kind = "box"
name = "wall_box"
size = [0.1, 2.0, 1.0]
xyz = [2.0, 0.0, 0.5]
"""


def WriteComposedRobotFile(folder, text=UR5_ON_PMB2, name="ur5_on_pmb2.toml"):
    path = folder / name
    path.write_text(text)
    return path
