"""mm_drake: wheeled mobile manipulators as stationary manipulators with nonholonomic joints.

The planar motion of the wheeled base becomes the first joints of one serial chain, and the
wheels' no-slip condition becomes the kinematic constraint ``A(q)ᵀ q̇ = 0``; with q̇ = S(q) η the
whole robot's kinematics (r = f(q), ṙ = B η, B = J S), dynamics (M = SᵀDS, eqs. 7-9) and
task-space control (eqs. 10-11) follow as for a fixed arm. Drake provides the multibody dynamics
(MultibodyPlant), the systems framework, the simulators and the scalar types.

The front door: everything a user needs is importable from here, e.g.

    from mm_drake import PioneerCyton5Dof, BuildClosedLoop, Simulate, Circle

    robot = PioneerCyton5Dof()
    loop = BuildClosedLoop(robot, Circle([0, 0], 1.0, 20.0, duration=20.0), Kp=4.0, Kd=4.0)
    result = Simulate(loop, 20.0, q0=[0.9, -0.4, 1.45, 0.25, -0.25])

Names load on first use (importing mm_drake itself is cheap). Units are SI throughout (m, rad,
kg, s, N, N m).
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# Public name -> the module that defines it.
_EXPORTS = {
    # robots
    "Robot": "mm_drake.robots.robot",
    "PioneerCyton5Dof": "mm_drake.robots.pioneer_cyton",
    "MakeRobot": "mm_drake.robots",
    "MakeWheelLevelRobot": "mm_drake.robots",
    "PRESETS": "mm_drake.robots",
    "FromUrdf": "mm_drake.robots.from_urdf",
    "UrdfRobot": "mm_drake.robots.from_urdf",
    "LoadRobotFile": "mm_drake.robots.robot_file",
    "Tiago": "mm_drake.robots.tiago",
    "RidgebackUr5": "mm_drake.robots.ridgeback_ur5",
    "Pr2": "mm_drake.robots.pr2",
    "TiagoPro": "mm_drake.robots.tiago_pro",
    "MountArm": "mm_drake.robots.mount",
    "PMB2_BASE_URDF": "mm_drake.robots",
    "RobotDescriptionWarning": "mm_drake.robots.from_urdf",
    "WriteUrdfFromDH": "mm_drake.robots.dh_urdf",
    "LinkMassProperties": "mm_drake.robots.dh_urdf",
    # kinematics
    "MobileManipulatorModel": "mm_drake.kinematics.model",
    "SerialChain": "mm_drake.kinematics.chain",
    "DHJoint": "mm_drake.kinematics.chain",
    "JointChain": "mm_drake.kinematics.joint_chain",
    "ChainJoint": "mm_drake.kinematics.joint_chain",
    "WheeledBase": "mm_drake.kinematics.bases",
    "DifferentialDriveBase": "mm_drake.kinematics.bases",
    "OmnidirectionalBase": "mm_drake.kinematics.bases",
    "CarLikeBase": "mm_drake.kinematics.bases",
    "TaskPosture": "mm_drake.kinematics.tasks",
    "MakeTaskPosture": "mm_drake.kinematics.tasks",
    "PoseSO3": "mm_drake.kinematics.tasks",
    "ExpSO3": "mm_drake.kinematics.so3",
    "LogSO3": "mm_drake.kinematics.so3",
    "LeftJacobianSO3": "mm_drake.kinematics.so3",
    "LeftJacobianInverseSO3": "mm_drake.kinematics.so3",
    # dynamics
    "MultibodyDynamics": "mm_drake.dynamics.multibody",
    "LoadMobileManipulatorPlant": "mm_drake.dynamics.multibody_plant",
    "ReducedDynamics": "mm_drake.dynamics.reduced",
    # control
    "TaskSpaceLaw": "mm_drake.control.task_space",
    "SingularityDamping": "mm_drake.control.task_space",
    "ValidateGain": "mm_drake.control.gains",
    "PredictedTaskEigenvalues": "mm_drake.control.gains",
    "QpOptions": "mm_drake.control.qp",
    "FrictionBudget": "mm_drake.control.qp",
    "TaskSpaceQp": "mm_drake.control.qp",
    "StaticNormalLoads": "mm_drake.robots.loads",
    "WheelLoads": "mm_drake.robots.loads",
    # systems
    "MobileManipulatorPlant": "mm_drake.systems.plant",
    "TaskSpaceController": "mm_drake.systems.controller",
    "DesiredPostureSource": "mm_drake.systems.desired",
    "QpTaskSpaceController": "mm_drake.systems.sampled",
    "SampledTaskSpaceController": "mm_drake.systems.sampled",
    "BuildClosedLoop": "mm_drake.systems.closed_loop",
    "ClosedLoop": "mm_drake.systems.closed_loop",
    "Simulate": "mm_drake.systems.closed_loop",
    "SimulationResult": "mm_drake.systems.closed_loop",
    # trajectories
    "Circle": "mm_drake.trajectories",
    "Lemniscate": "mm_drake.trajectories",
    "PointToPoint": "mm_drake.trajectories",
    "Waypoints": "mm_drake.trajectories",
    "Constant": "mm_drake.trajectories",
    "PoseTrajectory": "mm_drake.trajectories",
    "FilteredTargets": "mm_drake.reference_filter",
    "PoseCircle": "mm_drake.trajectories",
    "PosePointToPoint": "mm_drake.trajectories",
    # planning
    "PlanTrajectory": "mm_drake.planning.planner",
    "PlanKinematicTrajectory": "mm_drake.planning.planner",
    "PlanOptions": "mm_drake.planning.problem",
    "EndEffectorGoal": "mm_drake.planning.problem",
    "BaseGoal": "mm_drake.planning.problem",
    "Plan": "mm_drake.planning.plan",
    "LoadPlan": "mm_drake.planning.plan",
    "PlanningError": "mm_drake.planning.transcription",
    "PlaceBase": "mm_drake.planning.placement",
    "PlacementGrid": "mm_drake.planning.placement",
    "Reach": "mm_drake.planning.placement",
    "RecedingHorizonController": "mm_drake.planning.mpc",
    "MpcOptions": "mm_drake.planning.mpc",
    "MovingObstacle": "mm_drake.planning.mpc",
    "BuildMpcClosedLoop": "mm_drake.planning.mpc",
    "SimulateMpc": "mm_drake.planning.mpc",
    # live teleoperation
    "TeleopSession": "mm_drake.teleop.session",
    # scenarios
    "Scenario": "mm_drake.scenarios.scenario",
    "LawOptions": "mm_drake.control.task_space",
    "PAPER_EXAMPLE": "mm_drake.scenarios.paper_example",
    "TIAGO_EXAMPLE": "mm_drake.scenarios.tiago_example",
    "RunExample": "mm_drake.scenarios.example_run",
    # analysis
    "ConstraintMargins": "mm_drake.analysis.qp_plots",
    "PlotQpRun": "mm_drake.analysis.qp_plots",
    "RunKinematicChecks": "mm_drake.analysis.verification",
    "RunDynamicsChecks": "mm_drake.analysis.verification",
    "RunChecks": "mm_drake.analysis.verification",
    "RunClosedLoopChecks": "mm_drake.analysis.verification",
    "FormatChecks": "mm_drake.analysis.verification",
    "FormatModel": "mm_drake.analysis.printing",
    "WritePaperFigures": "mm_drake.analysis.plots",
    "PlotJointLimits": "mm_drake.analysis.plots",
    "DrawKinematicSketch": "mm_drake.analysis.sketch",
    "BasePlacementMap": "mm_drake.analysis.placement",
    "SaveAnimationHtml": "mm_drake.analysis.animation",
    # wheels, actuator limits, the contact twin
    "DifferentialDriveWheelBase": "mm_drake.kinematics.wheel_base",
    "ActuatorLimits": "mm_drake.dynamics.limits",
    "LimitReport": "mm_drake.robots.limits",
    "LimitError": "mm_drake.robots.limits",
    "LimitWarning": "mm_drake.robots.limits",
    "CalcSupportMargins": "mm_drake.robots.support",
    "ContactParameters": "mm_drake.contact.twin",
    "ContactTwin": "mm_drake.contact.twin",
    "BuildContactClosedLoop": "mm_drake.contact.closed_loop",
    "SimulateContact": "mm_drake.contact.closed_loop",
    "ComparePhysics": "mm_drake.contact.compare",
    "CircleScenario": "mm_drake.contact.scenarios",
    "RampedCircle": "mm_drake.contact.scenarios",
    "RampedPoseCircle": "mm_drake.contact.scenarios",
    "WriteComparisonFigures": "mm_drake.contact.plots",
    "SaveComparisonAnimationHtml": "mm_drake.contact.visualization",
    # the scene: obstacles, the robot's collision geometry, signed distances
    "Scene": "mm_drake.scene.scene",
    "LoadScene": "mm_drake.scene.scene",
    "Box": "mm_drake.scene.scene",
    "Cylinder": "mm_drake.scene.scene",
    "Capsule": "mm_drake.scene.scene",
    "Sphere": "mm_drake.scene.scene",
    "MeshObstacle": "mm_drake.scene.scene",
    "RobotCollisionGeometry": "mm_drake.scene.collision",
    "DistanceQuery": "mm_drake.scene.distance",
    "DistanceResult": "mm_drake.scene.distance",
    # generated code
    "GeneratedSources": "mm_drake.codegen",
    "WriteGeneratedSources": "mm_drake.codegen",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'mm_drake' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
