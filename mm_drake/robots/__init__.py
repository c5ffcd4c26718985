"""Robot presets, one module per robot (like Robotics Toolbox's ``models/DH``), and any wheeled
mobile manipulator from its URDF (:func:`FromUrdf`) or from a robot file
(:func:`LoadRobotFile`); an arm's URDF mounted on a base's (:func:`MountArm`, e.g. on
:data:`PMB2_BASE_URDF`); a URDF from a DH table and link masses (:func:`WriteUrdfFromDH`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from mm_drake.files import DATA_FILE_SUFFIXES
from mm_drake.robots.dh_urdf import LinkMassProperties, WriteUrdfFromDH
from mm_drake.robots.from_urdf import FromUrdf, RobotDescriptionWarning, UrdfRobot
from mm_drake.robots.mount import MountArm
from mm_drake.robots.pioneer_cyton import (
    PAPER_TABLE_1,
    PaperTable1ReadAsModified,
    PioneerCyton5Dof,
)
from mm_drake.robots.pr2 import Pr2
from mm_drake.robots.ridgeback_ur5 import RidgebackUr5
from mm_drake.robots.robot import Robot
from mm_drake.robots.robot_file import LoadRobotFile
from mm_drake.robots.tiago import Tiago
from mm_drake.robots.tiago_pro import TiagoPro

if TYPE_CHECKING:
    from mm_drake.kinematics.tasks import TaskPosture

__all__ = [
    "FromUrdf",
    "LinkMassProperties",
    "LoadRobotFile",
    "MakeRobot",
    "MakeWheelLevelRobot",
    "MountArm",
    "PAPER_TABLE_1",
    "PMB2_BASE_URDF",
    "PRESETS",
    "PaperTable1ReadAsModified",
    "PioneerCyton5Dof",
    "Pr2",
    "ROBOT_FILE_SUFFIXES",
    "RidgebackUr5",
    "Robot",
    "RobotDescriptionWarning",
    "Tiago",
    "TiagoPro",
    "UrdfRobot",
    "WriteUrdfFromDH",
]

#: Presets by name (the command line's --robot and a Scenario's robot field): name -> a
#: callable taking ``task=`` (and, for the Pioneer, ``convention=``) that returns a Robot.
PRESETS = {
    "pioneer": PioneerCyton5Dof,
    "pioneer_cyton_5dof": PioneerCyton5Dof,
    "tiago": Tiago,
    "ridgeback_ur5": RidgebackUr5,
    "pr2": Pr2,
    "tiago_pro": TiagoPro,
}

#: A bare differential-drive base to mount arms on (:func:`MountArm`): the PMB-2 base of PAL's
#: TIAGo, its figures from example-robot-data (``pmb2_base.urdf`` beside this module; its header
#: gives them), with a ``mount_link`` frame on its top.
PMB2_BASE_URDF = Path(__file__).resolve().parent / "pmb2_base.urdf"

#: The file name endings of robot files (:func:`LoadRobotFile`).
ROBOT_FILE_SUFFIXES = DATA_FILE_SUFFIXES


def MakeRobot(spec: str, task: str | TaskPosture | None = None, convention: str | None = None,
              **options: object) -> Robot:
    """The robot ``spec`` names: a preset of :data:`PRESETS` or a robot file (``.toml``,
    ``.yaml``, :func:`LoadRobotFile`), built with ``options`` (more of the robot's own options,
    e.g. a scenario's ``robot_options``); ``task`` (None: the robot's own) and, for the pioneer,
    ``convention`` (None: its standard DH convention), which any other robot refuses."""
    options = dict(options)
    if task is not None:
        options["task"] = task
    if convention is not None:
        if PRESETS.get(spec) is not PioneerCyton5Dof:
            raise ValueError(f"convention is the DH convention of the pioneer's table; the "
                             f"robot {spec!r} has none")
        options["convention"] = convention
    if spec in PRESETS:
        try:
            return PRESETS[spec](**options)
        except TypeError as err:
            raise ValueError(f"robot {spec!r}: {err}") from None
    if Path(str(spec)).suffix.lower() in ROBOT_FILE_SUFFIXES:
        return LoadRobotFile(spec, **options)
    raise ValueError(f"unknown robot {spec!r}: not a preset ({sorted(PRESETS)}) and not a robot "
                     f"file (a name ending in {', '.join(ROBOT_FILE_SUFFIXES)})")


#: What a robot at the wheel level is, and which robots have one (:func:`MakeWheelLevelRobot`).
_WHEEL_LEVEL_ROBOTS = ("which only a differential drive with its two wheel joints has: the "
                       "presets pioneer and tiago, or a robot file with base = "
                       "'differential_drive' and wheel_joints = [left, right]")


def MakeWheelLevelRobot(spec: str, *, purpose: str | None = None, **options: object) -> Robot:
    """``spec``'s robot (:func:`MakeRobot`) at the wheel level: its wheels' angles in q, their
    rates in η, the rolling constraints in A(q) (what a contact twin rolling the wheels on a
    floor needs). A preset without a wheel-level model, or a robot file whose base is not a
    differential drive with its wheel joints, is refused, saying which robots have one;
    ``purpose``: what needs the wheel level, in words, said first in that refusal."""
    import inspect

    purpose = purpose or "the wheel level (the wheels' angles in q, their rates in η)"
    which = f"{purpose}, {_WHEEL_LEVEL_ROBOTS}"
    if spec in PRESETS:
        try:
            parameters = inspect.signature(PRESETS[spec]).parameters
        except (TypeError, ValueError):
            parameters = {}
        if "wheel_level" not in parameters:
            raise ValueError(f"the preset {spec!r} has no wheel-level model; {which}")
    try:
        return MakeRobot(spec, **{**options, "wheel_level": True})
    except ValueError as err:
        if "wheel_level" in str(err):
            raise ValueError(f"{err}; {which}") from None
        raise
