"""Robot presets, one module per robot (like Robotics Toolbox's ``models/DH``)."""

from mm_drake.robots.pioneer_cyton import (
    PAPER_TABLE_1,
    PaperTable1ReadAsModified,
    PioneerCyton5Dof,
)

__all__ = ["PioneerCyton5Dof", "PAPER_TABLE_1", "PaperTable1ReadAsModified", "PRESETS"]

#: Presets by name, for the command line.
PRESETS = {"pioneer_cyton_5dof": PioneerCyton5Dof}
