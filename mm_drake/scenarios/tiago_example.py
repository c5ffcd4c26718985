"""A TIAGo scenario like the paper's Figure 2: PAL's TIAGo (differential drive, torso lift, 7-DOF
arm; ``mm_drake.robots.Tiago``) tracks a 6-D end-effector path, a circle with a changing tool
orientation, while its base drives, under the controller of Section 4 (eqs. 9-11) with the
orientation error on SO(3) (task ``"pose_so3"``), from a non-zero initial error. The choices
below are stated with their reasons, as the paper's example states its own
(``mm_drake.scenarios.paper_example``).

Desired trajectory: a :class:`~mm_drake.trajectories.PoseCircle` of radius 1.0 m about
(0.70, 1.32) m at a mean height of 0.93 m, counter-clockwise, period T = 20 s, the tool's
orientation ``R_d = Rz(ψ) Ry(β) R_0``:

- the path of the paper's example (R = 1 m, T = 20 s: 0.31 m/s, 0.10 m/s² centripetal) so the
  two robots can be compared; TIAGo's published top speed is 1.0 m/s, so the base works at a
  third of it;
- the tool points along the direction of travel: ``R_0`` has the tool's z axis (its approach
  axis, out of the gripper flange) along the heading frame's x, its x axis toward the centre,
  its y axis up, so the tool's yaw ψ turns by 2π per lap (a whole turn of the orientation, far
  from any small-angle regime of R_WE);
- the tool nods, β = 0.3 rad · sin(2θ'): twice per lap, ±17°, about the axis toward the centre,
  and the path rises and falls by ±0.1 m once per lap: every one of the six task coordinates
  moves, so the orientation error is exercised on SO(3) and not just about the vertical.

Initial state: q0 = (x, y, φ) = 0, torso 0.20 m (mid-range of [0, 0.35] m), arm
(1.5, 0, −1.5, 1.5, 0, 0, 0) rad: the arm reaches forward and to the left with the tool pointing
ahead (p_WE(q0) = (0.601, 0.369, 0.880) m), every arm joint at least 0.8 rad and the torso
0.15 m from its limits (``robot.position_limits()``, the URDF's), at rest. The desired pose starts
(0.099, −0.049, 0.050) m and 0.158 rad (a rotation about (0.45, 0, 0.89)) away, the size of the
paper example's initial error; and since the robot is at rest while the path moves, the initial
error rate is ṙ_d(0) = (0.31 m/s along x, ω_d(0) = 0.31 rad/s about z plus the nod's
0.19 rad/s).

Gains: K_p = ω_n² I, K_d = 2 ω_n I (critically damped per coordinate) with ω_n = 2 rad/s, the
paper example's, for the same reasons (about 6× the path's frequency; the error settles in
~3 s): eq. 10 holds exactly in e = (p_d − p_WE, Log(R_d R_WEᵀ)), so each of the six coordinates
decays as e^(−2t) (e0 + (ė0 + 2 e0) t).

Null space: ``"joint_limits"`` (k_null = 2 1/s, limit bands 10 % of each joint's range with
k_l = 100 1/s², k_m = 2 1/s² on ∇ ½ log det(B Bᵀ + ε² I)). TIAGo has m − p = 10 − 6 = 4
redundant actuator directions. Simulated over this lap: with the self-motion damping alone the
minimum-norm B⁺ lets the torso and ``arm_1_joint`` run past their limits; with the paper's
manipulability gradient (k_w = 20 on ∇w) ``arm_6_joint``, ``arm_7_joint`` and the torso do; with
``"joint_limits"`` every joint stays inside its limits (the torso, which the minimum-norm
solution uses for the vertical motion, comes within 0.04 m; every arm joint stays > 0.4 rad
away; ``benchmarks/bench_tiago.py`` prints the three margins), and the log-det term keeps
w = √det(B Bᵀ) above 1.7 (it starts at 1.82; without the term it falls to 1.05).

Integrator: ``runge_kutta3`` at accuracy 1e-6, as for the paper's example (the closed loop is not
stiff; the logged error follows eq. 10's analytic solution to ~2e-8 at this setting).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.scenarios.paper_example import SimulateExample
from mm_drake.scenarios.scenario import Scenario
from mm_drake.systems.closed_loop import BuildClosedLoop, ClosedLoop, SimulationResult
from mm_drake.systems.run_metrics import Summarize
from mm_drake.trajectories import PoseCircle

if TYPE_CHECKING:
    from mm_drake.robots.from_urdf import UrdfRobot

__all__ = [
    "TIAGO_EXAMPLE",
    "TIAGO_TOP_SPEED",
    "TiagoExampleConfig",
    "TiagoExampleRun",
    "BuildTiagoExample",
    "RunTiagoExample",
]

#: TIAGo's published top speed [m/s].
TIAGO_TOP_SPEED = 1.0


@dataclass(frozen=True)
class TiagoExampleConfig:
    """The TIAGo scenario's numbers (see the module docstring for the reasons)."""

    center: tuple = (0.70, 1.32, 0.93)  # m
    radius: float = 1.0  # m
    period: float = 20.0  # s
    #: R_0, the tool's orientation in the heading frame (rows): tool z along the travel
    #: direction, tool x toward the centre, tool y up.
    tool_orientation: tuple = ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    tilt: float = 0.3  # rad
    tilt_cycles: float = 2.0  # nods per lap
    vertical_amplitude: float = 0.1  # m
    vertical_cycles: float = 1.0  # per lap
    phase: float = -0.5 * math.pi  # rad: start at the circle's bottom, moving along +x
    duration: float = 20.0  # s
    q0: tuple = (0.0, 0.0, 0.0, 0.20, 1.5, 0.0, -1.5, 1.5, 0.0, 0.0, 0.0)  # (m, m, rad, m, rad..)
    eta0: tuple = (0.0,) * 10
    natural_frequency: float = 2.0  # ω_n, rad/s
    null_space: str = "joint_limits"
    null_space_damping: float = 2.0  # k_null, 1/s
    limit_gain: float = 100.0  # k_l, 1/s²
    limit_margin: float = 0.1  # β, of each joint's range
    log_manipulability_gain: float = 2.0  # k_m, 1/s²
    integrator: str = "runge_kutta3"
    accuracy: float = 1e-6
    log_period: float = 0.01  # s
    desired_input: str = "stacked"

    @property
    def Kp(self) -> np.ndarray:
        """K_p = ω_n² I (6 × 6)."""
        return self.natural_frequency**2 * np.eye(6)

    @property
    def Kd(self) -> np.ndarray:
        """K_d = 2 ω_n I (critically damped)."""
        return 2.0 * self.natural_frequency * np.eye(6)

    def TrajectoryOptions(self, duration: float | None = None) -> dict:
        """The PoseCircle's keyword arguments (plain data)."""
        return dict(center=tuple(self.center), radius=self.radius, period=self.period,
                    orientation=tuple(tuple(row) for row in self.tool_orientation),
                    heading="tangent", tilt=self.tilt, tilt_cycles=self.tilt_cycles,
                    vertical_amplitude=self.vertical_amplitude,
                    vertical_cycles=self.vertical_cycles, phase=self.phase,
                    duration=self.duration if duration is None else duration)

    def MakeTrajectory(self, duration: float | None = None) -> PoseCircle:
        """The desired pose, defined on [0, duration] (default: the config's duration)."""
        return PoseCircle(**self.TrajectoryOptions(duration))

    def ControllerOptions(self) -> dict:
        """The null-space options of the joint-limit mode."""
        return dict(limit_gain=self.limit_gain, limit_margin=self.limit_margin,
                    log_manipulability_gain=self.log_manipulability_gain)

    def AsScenario(self, duration: float | None = None) -> Scenario:
        """The same run as a plain-data :class:`~mm_drake.scenarios.scenario.Scenario`."""
        options = self.TrajectoryOptions(duration)
        options.pop("duration")
        return Scenario(
            robot="tiago", trajectory={"kind": "pose_circle", **options},
            Kp=self.natural_frequency**2, Kd=2.0 * self.natural_frequency,
            null_space=self.null_space, null_space_damping=self.null_space_damping,
            q0=tuple(self.q0), eta0=tuple(self.eta0), integrator=self.integrator,
            accuracy=self.accuracy, duration=self.duration if duration is None else duration,
            log_period=self.log_period, desired_input=self.desired_input,
            controller_options=self.ControllerOptions())


#: The scenario as used for the figures and the command line (``mm-drake simulate --robot
#: tiago``).
TIAGO_EXAMPLE = TiagoExampleConfig()


def BuildTiagoExample(config: TiagoExampleConfig = TIAGO_EXAMPLE, duration: float | None = None,
                      robot: UrdfRobot | None = None, **kwargs: object) -> ClosedLoop:
    """The scenario's closed loop (``BuildClosedLoop``; ``kwargs`` go to it, e.g.
    ``controller_dynamics``, ``log_period`` or the gains ``Kp``, ``Kd``) on TIAGo (or
    ``robot``, a TIAGo made already, with the task ``"pose_so3"``)."""
    from mm_drake.robots import Tiago

    robot = Tiago() if robot is None else robot
    if robot.model.task.name != "pose_so3" or robot.model.num_actuators() != 10:
        raise ValueError(f"the TIAGo scenario needs TIAGo with the task 'pose_so3'; got "
                         f"{robot!r}")
    Kp, Kd = kwargs.pop("Kp", config.Kp), kwargs.pop("Kd", config.Kd)
    options = dict(null_space=config.null_space, null_space_damping=config.null_space_damping,
                   log_period=config.log_period, desired_input=config.desired_input,
                   **config.ControllerOptions())
    options.update(kwargs)
    return BuildClosedLoop(robot, config.MakeTrajectory(duration), Kp, Kd, **options)


@dataclass
class TiagoExampleRun:
    """What :func:`RunTiagoExample` produced."""

    config: TiagoExampleConfig
    closed_loop: ClosedLoop
    result: SimulationResult
    files: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)


def RunTiagoExample(out_dir: str | os.PathLike[str], duration: float | None = None, *,
                    config: TiagoExampleConfig = TIAGO_EXAMPLE,
                    robot: UrdfRobot | None = None, integrator: str | None = None,
                    accuracy: float | None = None,
                    progress: Callable[[float, float], object] | None = None,
                    figures: bool = True, save_data: bool = True,
                    animation: bool = False) -> TiagoExampleRun:
    """Simulates the TIAGo scenario and writes its figures (PNG and SVG), logs and, with
    ``animation=True``, a Meshcat animation with TIAGo's meshes (``tiago_example.html``).

    Args:
        out_dir: the output folder (created).
        duration: simulated time [s] (default the config's 20 s; shorter for quick runs).
        config: the scenario.
        robot: a TIAGo made already (default ``Tiago()``).
        integrator, accuracy: override the config's.
        progress: ``callback(t, duration)`` after every step.
        figures: write the figures (``WritePaperFigures`` and ``PlotJointLimits``).
        save_data: write ``tiago_example.npz`` and ``tiago_example.csv``.
        animation: write ``tiago_example.html``.

    Returns:
        A :class:`TiagoExampleRun`; its summary is ``mm_drake.systems.run_metrics.Summarize``'s,
        the joint-limit margin included (``joint_limit_margin``, ``joint_limit_joint``).
    """
    out, closed_loop, result, files = SimulateExample(
        config, lambda span: BuildTiagoExample(config, duration=span, robot=robot), out_dir,
        "tiago_example", duration, integrator=integrator, accuracy=accuracy, progress=progress,
        figures=figures, save_data=save_data)
    if figures:
        from mm_drake.analysis.plots import PlotJointLimits

        files += PlotJointLimits(result, closed_loop.robot.position_limits(), out,
                                 margin=config.limit_margin)
    if animation:
        from mm_drake.analysis.visualization import SaveAnimationHtml

        files.append(SaveAnimationHtml(out / "tiago_example.html", result.times, result.q,
                                       robot=closed_loop.robot,
                                       r_desired_path=result.r_d[:, :3],
                                       r_actual_path=result.r[:, :3]))
    summary = Summarize(result, closed_loop.model, closed_loop.robot)
    return TiagoExampleRun(config=config, closed_loop=closed_loop, result=result, files=files,
                           summary=summary)
