"""Live teleoperation: drive the robot from the browser, in real time.

:class:`~mm_drake.teleop.session.TeleopSession` runs a scenario's closed loop at real time
while the user moves the end effector's target on a Meshcat page
(:class:`~mm_drake.teleop.page.TeleopPage`); the target is filtered into a smooth reference
(:class:`mm_drake.reference_filter.FilteredTargets`), and the session saves as a run with the
scenario file that replays it. ``mm-drake teleop`` is the same from the command line.
"""

from mm_drake.teleop.page import (
    GamepadCommand,
    PageInput,
    TargetPose,
    TeleopPage,
)
from mm_drake.teleop.session import (
    DEFAULT_FILTER_FREQUENCY,
    FRAME_PERIOD,
    SESSION_FILES,
    SessionReport,
    TeleopScenario,
    TeleopSession,
)

__all__ = [
    "DEFAULT_FILTER_FREQUENCY",
    "FRAME_PERIOD",
    "GamepadCommand",
    "PageInput",
    "SESSION_FILES",
    "SessionReport",
    "TargetPose",
    "TeleopPage",
    "TeleopScenario",
    "TeleopSession",
]
