"""A robot described by a small file: which URDF, which base, which end effector.

:func:`LoadRobotFile` reads a TOML file (``.toml``) or a YAML file (``.yaml``/``.yml``, read with
Drake's own YAML reader) and returns :func:`~mm_drake.robots.from_urdf.FromUrdf`'s robot. A
TOML example::

    # my_robot.toml
    name = "TIAGo"
    urdf = "package://example-robot-data/robots/tiago_description/robots/tiago_no_hand.urdf"
    base = "differential_drive"           # or "omnidirectional", "car_like"
    end_effector = "arm_tool_link"
    task = "pose_so3"
    wheel_joints = ["wheel_left_joint", "wheel_right_joint"]
    point_mass_links = ["base_antenna_left_link", "base_antenna_right_link"]
    angle_snap = 1e-10

    [locked_joints]
    head_1_joint = 0.0
    head_2_joint = 0.0

Fields (``urdf``, ``base`` and ``end_effector`` are required; the others are optional and are
``FromUrdf``'s keyword arguments of the same name):

- ``urdf``: the URDF file, relative to the robot file's folder (or absolute), or a
  ``package://`` URI;
- ``base`` (string), ``end_effector`` (string), ``task`` (string), ``name`` (string);
- ``locked_joints`` (table: joint name → number), ``wheel_joints`` (array of strings),
  ``point_mass_links`` (array of strings);
- ``package_paths`` (table: package name → folder, relative to the robot file's folder);
- ``wheel_radius``, ``track``, ``reference_offset``, ``wheelbase``, ``angle_snap`` (numbers);
- ``inertia_repair`` (string: ``"point_mass"``, ``"geometry"`` or ``"refuse"``,
  :mod:`mm_drake.robots.repairs`);
- ``end_effector_offset`` (table: ``xyz`` [m] and ``rpy`` [rad], arrays of 3 numbers, each 0
  where left out): X_LE, E in the frame of the link ``end_effector``; ``end_effector_frame``
  (string): that frame's name;
- ``mount`` (table): the robot is an arm mounted on the base ``urdf`` names
  (:func:`~mm_drake.robots.mount.MountArm`): ``arm`` (string, required: the arm's URDF,
  relative to the robot file's folder or a ``package://`` URI), ``parent_link`` (string,
  required: the base's link it is fixed to), ``xyz`` and ``rpy`` (arrays of 3 numbers, the
  pose of the arm's root frame there, m and rad), ``prefix`` (string, before the arm's names).
  The composed URDF is written into mm_drake's cache folder; the other fields (the end
  effector, wheel joints, locked joints) name the composed file's links and joints, e.g.::

      urdf = "package://mm_drake/robots/pmb2_base.urdf"   # mm_drake's own bare base
      base = "differential_drive"
      end_effector = "panda_hand_tcp"
      wheel_joints = ["wheel_left_joint", "wheel_right_joint"]
      [mount]
      arm = "package://example-robot-data/robots/panda_description/urdf/panda.urdf"
      parent_link = "mount_link"
      xyz = [0.0, 0.0, 0.0]
- ``wheel_level`` (true or false): the wheel-level model of a differential drive with its
  ``wheel_joints`` (``FromUrdf``'s ``wheel_level``: q gains the wheel angles);
  :func:`LoadRobotFile`'s keyword of the same name replaces it (``mm-drake compare-physics``
  runs every robot at the wheel level);
- ``gravity_compensated_joints`` (array of strings): joints whose gravity torque a passive
  mechanism carries where the real robot has one (PR2's spring counterbalance of each arm's
  ``*_shoulder_lift_joint`` and ``*_upper_arm_roll_joint``): the effort limit of such a joint
  bounds τ_j minus its holding torque against gravity, not τ_j
  (``Robot.DeclareGravityCompensation``, :mod:`mm_drake.robots.limits`). The dynamics are
  unchanged: τ is the whole joint torque, the mechanism's share included.

Numbers may be written ``1e-10`` in YAML too (YAML 1.1 reads that as a string; it is taken as
the number it means, as in scenario files). Every error names the file and the field: an
unknown field (with the close names), a value of the wrong type, a missing required field, a
file that is not TOML/YAML (read by :func:`mm_drake.files.ReadDataFile`, as scenario and
campaign files are), and whatever ``FromUrdf`` refuses.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.files import AsNumber, DataFile, IsNumber, UnknownField, WrongField

if TYPE_CHECKING:
    from mm_drake.kinematics.tasks import TaskPosture
    from mm_drake.robots.from_urdf import UrdfRobot

__all__ = ["LoadRobotFile", "ROBOT_FILE_FIELDS"]

_STRING, _NUMBER, _STRINGS, _NUMBER_TABLE, _STRING_TABLE, _BOOLEAN = (
    "a string", "a number", "an array of strings", "a table of joint name -> number",
    "a table of package name -> folder", "true or false")
_POSE = "a table with xyz (m) and rpy (rad), each an array of 3 numbers"
_MOUNT = ("a table with arm and parent_link (strings), xyz and rpy (arrays of 3 numbers) and "
          "prefix (a string)")

#: The fields of a robot file and what each holds.
ROBOT_FILE_FIELDS = {
    "urdf": _STRING,
    "base": _STRING,
    "end_effector": _STRING,
    "task": _STRING,
    "name": _STRING,
    "locked_joints": _NUMBER_TABLE,
    "wheel_joints": _STRINGS,
    "point_mass_links": _STRINGS,
    "package_paths": _STRING_TABLE,
    "wheel_radius": _NUMBER,
    "track": _NUMBER,
    "reference_offset": _NUMBER,
    "wheelbase": _NUMBER,
    "angle_snap": _NUMBER,
    "inertia_repair": _STRING,
    "end_effector_offset": _POSE,
    "end_effector_frame": _STRING,
    "mount": _MOUNT,
    "gravity_compensated_joints": _STRINGS,
    "wheel_level": _BOOLEAN,
}
_REQUIRED = ("urdf", "base", "end_effector")


def _Vector3(where, field, value):
    if not (isinstance(value, list) and len(value) == 3 and all(IsNumber(v) for v in value)):
        raise WrongField(where, field, "an array of 3 numbers", value)
    return [AsNumber(v) for v in value]


def _Table(where, field, value, fields, required=()):
    """A table's entries checked: strings, or (``xyz``, ``rpy``) arrays of 3 numbers."""
    if not isinstance(value, dict):
        raise WrongField(where, field, ROBOT_FILE_FIELDS[field], value)
    out = {}
    for key, entry in value.items():
        if key not in fields:
            raise UnknownField(where, key, fields, prefix=f"{field}.")
        if key in ("xyz", "rpy"):
            out[key] = _Vector3(where, f"{field}.{key}", entry)
        elif not isinstance(entry, str) or (entry == "" and key != "prefix"):
            raise WrongField(where, f"{field}.{key}", _STRING, entry)
        else:
            out[key] = entry
    for key in required:
        if key not in out:
            raise ValueError(f"{where}: field {field!r} needs {key!r} "
                             f"({ROBOT_FILE_FIELDS[field]})")
    return out


def _Checked(where, field, value):
    """The value of ``field`` read from the file, checked (numbers as numbers)."""
    expected = ROBOT_FILE_FIELDS[field]
    if expected == _POSE:
        return _Table(where, field, value, ("xyz", "rpy"))
    if expected == _MOUNT:
        return _Table(where, field, value, ("arm", "parent_link", "xyz", "rpy", "prefix"),
                      required=("arm", "parent_link"))
    if expected == _STRING:
        ok = isinstance(value, str) and value != ""
    elif expected == _BOOLEAN:
        ok = isinstance(value, bool)
    elif expected == _NUMBER:
        ok = IsNumber(value)
    elif expected == _STRINGS:
        ok = isinstance(value, list) and all(isinstance(v, str) for v in value)
    elif expected == _NUMBER_TABLE:
        ok = isinstance(value, dict) and all(IsNumber(v) for v in value.values())
    else:
        ok = isinstance(value, dict) and all(isinstance(v, str) for v in value.values())
    if not ok:
        raise WrongField(where, field, expected, value)
    if expected == _NUMBER:
        return AsNumber(value)
    if expected == _NUMBER_TABLE:
        return {k: AsNumber(v) for k, v in value.items()}
    return value


def _Mounted(where, folder, mount, base, package_paths):
    """The URDF of the robot file's ``mount``: its arm on the base (written by MountArm)."""
    from mm_drake.robots.mount import MountArm

    arm = mount["arm"]
    if not arm.startswith(("package://", "model://")):
        arm = folder / Path(arm).expanduser()
        if not arm.is_file():
            raise ValueError(f"{where}: field 'mount.arm': the URDF {mount['arm']!r} was not "
                             f"found (looked for {arm})")
    try:
        return MountArm(arm, base, parent_link=mount["parent_link"],
                        xyz=mount.get("xyz", (0.0, 0.0, 0.0)),
                        rpy=mount.get("rpy", (0.0, 0.0, 0.0)), prefix=mount.get("prefix", ""),
                        package_paths=package_paths or None)
    except ValueError as err:
        raise ValueError(f"{where}: field 'mount': {err}") from None


def LoadRobotFile(path: str | os.PathLike[str], *,
                  task: str | TaskPosture | None = None,
                  wheel_level: bool | None = None) -> UrdfRobot:
    """The robot a TOML or YAML robot file describes (see the module docstring); ``task`` and
    ``wheel_level``, if given, replace the file's.

    Raises:
        ValueError: naming the file and the field that is wrong (or the file that is missing).
    """
    from mm_drake.robots.from_urdf import FromUrdf

    file = DataFile.Read(path, "robot file")
    data, where, folder = file.data, file.where, file.folder
    for field in data:
        if field not in ROBOT_FILE_FIELDS:
            raise UnknownField(where, field, ROBOT_FILE_FIELDS)
    for field in _REQUIRED:
        if field not in data:
            raise ValueError(f"{where}: missing required field {field!r} "
                             f"({ROBOT_FILE_FIELDS[field]}); required: {list(_REQUIRED)}")
    data = {field: _Checked(where, field, value) for field, value in data.items()}
    kwargs = {k: v for k, v in data.items()
              if k not in ("urdf", "package_paths", "gravity_compensated_joints", "mount")}
    if task is not None:
        kwargs["task"] = task
    if wheel_level is not None:
        if not isinstance(wheel_level, (bool, np.bool_)):
            raise ValueError(f"LoadRobotFile: wheel_level must be True, False or None; got "
                             f"{wheel_level!r}")
        kwargs["wheel_level"] = bool(wheel_level)
    for key in ("wheel_joints", "point_mass_links"):
        if key in kwargs:
            kwargs[key] = tuple(kwargs[key])
    package_paths = {name: str((folder / Path(p).expanduser()).resolve())
                     for name, p in data.get("package_paths", {}).items()}
    urdf = data["urdf"]
    if not urdf.startswith(("package://", "model://")):
        urdf = folder / Path(urdf).expanduser()
        if not urdf.is_file():
            raise ValueError(f"{where}: field 'urdf': the URDF {data['urdf']!r} was "
                             f"not found (looked for {urdf})")
    if "end_effector_offset" in kwargs:
        from pydrake.math import RigidTransform, RollPitchYaw

        pose = kwargs["end_effector_offset"]
        kwargs["end_effector_offset"] = RigidTransform(RollPitchYaw(pose.get("rpy", [0.0] * 3)),
                                                       pose.get("xyz", [0.0] * 3))
    if "mount" in data:
        urdf = _Mounted(where, folder, data["mount"], urdf, package_paths)
    try:
        robot = FromUrdf(urdf, package_paths=package_paths or None, **kwargs)
    except ValueError as err:
        raise ValueError(f"{where}: {err}") from None
    if "gravity_compensated_joints" in data:
        try:
            robot.DeclareGravityCompensation(data["gravity_compensated_joints"])
        except ValueError as err:
            raise ValueError(f"{where}: field 'gravity_compensated_joints': {err}") from None
    return robot
