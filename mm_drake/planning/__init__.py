"""Planning: trajectories that respect the wheels, found by optimization.

- :func:`PlanTrajectory` (``planner.py``): from a start state to an end-effector or base goal,
  on the reduced dynamics of eq. 8 or the kinematic model (:func:`PlanKinematicTrajectory`),
  with the robot's efforts, speeds, joint limits, the scene's distances and the friction
  budget as constraints, solved by SNOPT or IPOPT;
- the transcription (``transcription.py``): Hermite-Simpson collocation on (q, η);
- :class:`Plan` (``plan.py``): the knots, as Drake trajectories (state, τ, the task posture the
  controllers take), saved and loaded as files;
- goals and options (``problem.py``);
- replanning (``mpc.py``): :class:`RecedingHorizonController`, the MPC as a Drake system,
  reading moving obstacles from a port (:class:`MovingObstacleSource`);
- where the base should stand (``placement.py``): :func:`Reach`, :func:`PlaceBase`,
  :func:`PlacementGrid`.
"""

from mm_drake.planning.guess import BaseRoute, GoalConfiguration, InterpolatedGuess
from mm_drake.planning.mpc import (
    BuildMpcClosedLoop,
    MovingObstacle,
    MovingObstacleSource,
    MpcOptions,
    RecedingHorizonController,
    SimulateMpc,
)
from mm_drake.planning.placement import (
    ArmManipulability,
    PlaceBase,
    Placement,
    PlacementGrid,
    PositionGoals,
    Reach,
    ReachResult,
)
from mm_drake.planning.plan import (
    LoadPlan,
    Plan,
    PlanPoseTrajectory,
    PlanPostureTrajectory,
)
from mm_drake.planning.planner import PlanKinematicTrajectory, PlanTrajectory
from mm_drake.planning.problem import BaseGoal, EndEffectorGoal, PlanOptions
from mm_drake.planning.transcription import PlanningError, SolveAttempt, Transcription

__all__ = ["ArmManipulability", "BaseGoal", "BaseRoute", "BuildMpcClosedLoop", "EndEffectorGoal",
           "GoalConfiguration", "MovingObstacle", "MovingObstacleSource", "MpcOptions",
           "RecedingHorizonController", "SimulateMpc",
           "InterpolatedGuess", "LoadPlan", "PlaceBase", "Placement", "PlacementGrid", "Plan",
           "PlanKinematicTrajectory", "PlanOptions", "PlanPoseTrajectory",
           "PlanPostureTrajectory", "PlanTrajectory", "PlanningError", "PositionGoals", "Reach",
           "ReachResult", "SolveAttempt", "Transcription"]
