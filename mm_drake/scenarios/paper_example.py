"""The paper's Figure 2 scenario: the 5-DOF Pioneer 3-DX + Cyton robot tracking an end-effector
planar pose r_d(t) = (x_d, y_d, φ_d) under the controller of Section 4 (eqs. 9-11), from a
non-zero initial error. The paper gives neither the trajectory, the gains, the initial state nor
the duration; the choices below are stated with their reasons.

Desired trajectory: a counter-clockwise circle of radius R = 1.0 m about the origin, period
T = 20 s, with the end effector's yaw along the direction of travel (``heading="tangent"``).

- Reach: the arm is 0.150 + 0.168 = 0.318 m long and rides ahead of the base, which drives a
  slightly larger circle (radius 1.025 m in the simulation; at most √(1.0² + 0.318²) = 1.05 m
  with the arm straight): a smooth unicycle path, no cusps.
- Speed: the end effector moves at R ω = 2π/20 ≈ 0.31 m/s and the base at 0.32 m/s,
  about a quarter of the Pioneer 3-DX's published 1.2 m/s top speed; the yaw rate is 0.31 rad/s
  and the centripetal acceleration R ω² ≈ 0.10 m/s² (0.01 g: no slipping on a floor).
- One period, 20 s, is simulated: long enough to see the error converge (below) and then the
  steady tracking of a whole lap.

Initial state: q0 = (0.90 m, −0.40 m, 1.45 rad, 0.25 rad, −0.25 rad), at rest (η0 = 0), while
r_d(0) = (1.0 m, 0, π/2). The initial error r̃(0) ≈ (0.099 m, 0.084 m, 0.121 rad) and, since
the robot is at rest and the desired pose is moving, r̃̇(0) = ṙ_d(0) = (0, 0.31 m/s, 0.31 rad/s).
The arm starts bent (θ4 = 0.25 rad), well away from the planar-pose singularity θ4 = ±π/2
(manipulability 0.206 of a maximum 0.212).

Gains: K_p = ω_n² I and K_d = 2 ω_n I (critically damped, no overshoot per coordinate) with
ω_n = 2 rad/s:

- about 6× the trajectory's own frequency 2π/20 = 0.31 rad/s, so tracking errors from the
  feed-forward's small model mismatches are corrected well inside a lap;
- slow enough for the actuators: the error correction K_p r̃ + K_d r̃̇ it commands is largest at
  t = 0, (0.40 m/s², 1.59 m/s², 1.74 rad/s²), and decays with time constant 0.5 s; the base
  speed it adds keeps the base far below 1.2 m/s (0.41 m/s peak, simulated);
- the error settles (2 %) in about 5.8/ω_n ≈ 2.9 s, a seventh of the simulated 20 s: Figure 2's
  converging error, then a flat line.

Null space: ``null_space="manipulability"`` (gain k_w = 20, damping k_null = 2 1/s). With the
default self-motion damping alone, the minimum-norm B⁺ splits every heading change equally
between the base (φ̇) and joint 4 (θ̇4), so θ4 turns with the base and reaches the singularity
θ4 = π/2 after about a quarter lap. The manipulability gradient keeps θ4 near 0 instead
(its linearization about θ4 = 0 is the null-space mode s² + k_null s + k_w a4 / √2, a damped
1 rad/s oscillation, tested).

Integrator: Drake's error-controlled ``runge_kutta3`` with accuracy 1e-6. The closed loop is
not stiff (its fastest designed mode is 2 rad/s), so an explicit scheme is right; among them,
with the loggers sampling at 100 Hz every step ends at a 10 ms sample at the latest, and there
RK3's 3 evaluations per step beat RK5's 7 and Bogacki-Shampine's 4 (measured over the 20 s:
6 639 derivative evaluations against 14 000 and 8 000; without loggers RK5 would need only
1 610). The accuracy keeps the integration error a thousand times below the millimetre scale of
the figures: the eq. 10 test shows the logged error following the analytic one to 4e-8 at this
setting. The base's speed peaks at 0.41 m/s (the initial error's correction), a third of the
top speed; the largest force is the 17 N push at t = 0.

Wiring: the desired posture reaches the controller through ONE stacked port [r_d; ṙ_d; r̈_d]
(``desired_input="stacked"``) rather than the three ports r_d, rdot_d, rddot_d: the same numbers
(the closed loop is bit for bit the same, tested) for one port read and one source callback per
evaluation instead of three (what it saves: ``benchmarks/bench_closed_loop.py``, the variant
"separate"). The source still has the three separate outputs, which
the loggers record.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from mm_drake.scenarios.scenario import Scenario

__all__ = ["PAPER_EXAMPLE", "PIONEER_3DX_TOP_SPEED", "PaperLemniscateScenario"]

#: Published top speed of the Pioneer 3-DX [m/s].
PIONEER_3DX_TOP_SPEED = 1.2

#: The Figure 2 scenario (the module docstring gives every number's reason): the one
#: description of the run that ``mm-drake demo``, the figures, the tests and the benchmarks use
#: (``PAPER_EXAMPLE.Run()``, ``PAPER_EXAMPLE.Build()``, ``mm_drake.scenarios.RunExample``).
PAPER_EXAMPLE = Scenario(
    robot="pioneer",
    trajectory={"kind": "circle", "center": (0.0, 0.0), "radius": 1.0, "period": 20.0,
                "heading": "tangent"},
    natural_frequency=2.0, damping_ratio=1.0,
    null_space="manipulability", null_space_damping=2.0, manipulability_gain=20.0,
    q0=(0.90, -0.40, 1.45, 0.25, -0.25), eta0=(0.0, 0.0, 0.0, 0.0),
    integrator="runge_kutta3", accuracy=1e-6, duration=20.0, log_period=0.01,
    desired_input="stacked")


def PaperLemniscateScenario(duration: float | None = None) -> Scenario:
    """The Figure 2 run's robot, gains and options on a figure-eight (the lemniscate of
    Gerono, ``mm_drake.trajectories.Lemniscate``) of half-width the circle's radius about its
    centre, one lap in two of its periods, the yaw along the tangent: the robot starts at rest
    with its arm at (0.25, −0.25) rad, its heading the path's at t = 0, and the end effector
    0.1 m behind and 0.05 m to the right of the path's start, (+0.1, −0.05) m in W
    (``mm-drake simulate --trajectory lemniscate``); ``duration`` default the example's."""
    from mm_drake.robots import PioneerCyton5Dof
    from mm_drake.trajectories import Lemniscate

    circle = PAPER_EXAMPLE.trajectory
    duration = PAPER_EXAMPLE.duration if duration is None else duration
    options = {"center": circle["center"], "a": circle["radius"],
               "period": 2.0 * circle["period"], "heading": "tangent"}
    r0 = Lemniscate(**options, duration=duration).value(0.0)[:, 0]
    q0 = np.array([0.0, 0.0, r0[2], 0.25, -0.25])
    q0[:2] += r0[:2] - PioneerCyton5Dof().model.CalcPosture(q0)[:2] + (0.1, -0.05)
    return replace(PAPER_EXAMPLE, trajectory={"kind": "lemniscate", **options},
                   q0=tuple(q0.tolist()), duration=duration)
