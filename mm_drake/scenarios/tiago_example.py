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

from mm_drake.scenarios.scenario import Scenario

__all__ = ["TIAGO_EXAMPLE", "TIAGO_TOP_SPEED"]

#: TIAGo's published top speed [m/s].
TIAGO_TOP_SPEED = 1.0

#: The TIAGo scenario (the module docstring gives every number's reason): what ``mm-drake
#: simulate --robot tiago`` runs (``TIAGO_EXAMPLE.Run()``, ``TIAGO_EXAMPLE.Build()``,
#: ``mm_drake.scenarios.RunExample``). The tool's orientation R_0 in the heading frame (rows):
#: tool z along the travel direction, tool x toward the centre, tool y up; the circle starts at
#: its bottom, moving along +x (phase −π/2).
TIAGO_EXAMPLE = Scenario(
    robot="tiago",
    trajectory={"kind": "pose_circle", "center": (0.70, 1.32, 0.93), "radius": 1.0,
                "period": 20.0, "orientation": ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
                "heading": "tangent", "tilt": 0.3, "tilt_cycles": 2.0,
                "vertical_amplitude": 0.1, "vertical_cycles": 1.0, "phase": -0.5 * math.pi},
    natural_frequency=2.0, damping_ratio=1.0,
    null_space="joint_limits", null_space_damping=2.0,
    controller_options={"limit_gain": 100.0, "limit_margin": 0.1,
                        "log_manipulability_gain": 2.0},
    q0=(0.0, 0.0, 0.0, 0.20, 1.5, 0.0, -1.5, 1.5, 0.0, 0.0, 0.0), eta0=(0.0,) * 10,
    integrator="runge_kutta3", accuracy=1e-6, duration=20.0, log_period=0.01,
    desired_input="stacked")
