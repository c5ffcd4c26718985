"""Robot presets, one module per robot (like Robotics Toolbox's ``models/DH``), and any wheeled
mobile manipulator from its URDF (:func:`FromUrdf`) or from a robot file
(:func:`LoadRobotFile`); an arm's URDF mounted on a base's (:func:`MountArm`, e.g. on
:data:`PMB2_BASE_URDF`); a URDF from a DH table and link masses (:func:`WriteUrdfFromDH`)."""

from pathlib import Path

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

__all__ = [
    "FromUrdf",
    "LinkMassProperties",
    "LoadRobotFile",
    "MakeRobot",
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


def MakeRobot(spec: str, **options) -> Robot:
    """The robot ``spec`` names: a preset of :data:`PRESETS` or a robot file (``.toml``,
    ``.yaml``), built with ``options`` (e.g. ``task=``)."""
    if spec in PRESETS:
        try:
            return PRESETS[spec](**options)
        except TypeError as err:
            raise ValueError(f"robot {spec!r}: {err}") from None
    if Path(str(spec)).suffix.lower() in ROBOT_FILE_SUFFIXES:
        return LoadRobotFile(spec, **options)
    raise ValueError(f"unknown robot {spec!r}: not a preset ({sorted(PRESETS)}) and not a robot "
                     f"file (a name ending in {', '.join(ROBOT_FILE_SUFFIXES)})")
