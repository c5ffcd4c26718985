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
evaluation instead of three, 5-7 % of a closed-loop derivative evaluation
(``benchmarks/bench_closed_loop.py``). The source still has the three separate outputs, which
the loggers record.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from mm_drake.robots import PioneerCyton5Dof
from mm_drake.scenarios.scenario import Scenario
from mm_drake.systems.closed_loop import BuildClosedLoop, ClosedLoop, Simulate, SimulationResult
from mm_drake.systems.run_metrics import Summarize
from mm_drake.trajectories import Circle

if TYPE_CHECKING:
    from mm_drake.robots.robot import Robot

__all__ = [
    "PAPER_EXAMPLE",
    "PIONEER_3DX_TOP_SPEED",
    "PaperExampleConfig",
    "PaperExampleRun",
    "BuildPaperExample",
    "ExampleConfig",
    "RunPaperExample",
    "SimulateExample",
]

#: Published top speed of the Pioneer 3-DX [m/s].
PIONEER_3DX_TOP_SPEED = 1.2


@dataclass(frozen=True)
class PaperExampleConfig:
    """The Figure 2 scenario's numbers (see the module docstring for the reasons)."""

    center: tuple = (0.0, 0.0)  # m
    radius: float = 1.0  # m
    period: float = 20.0  # s
    duration: float = 20.0  # s
    q0: tuple = (0.90, -0.40, 1.45, 0.25, -0.25)  # (m, m, rad, rad, rad)
    eta0: tuple = (0.0, 0.0, 0.0, 0.0)  # (m/s, rad/s, rad/s, rad/s)
    natural_frequency: float = 2.0  # ω_n, rad/s
    null_space: str = "manipulability"
    null_space_damping: float = 2.0  # k_null, 1/s
    manipulability_gain: float = 20.0  # k_w
    integrator: str = "runge_kutta3"
    accuracy: float = 1e-6
    log_period: float = 0.01  # s
    desired_input: str = "stacked"  # one [r_d; ṙ_d; r̈_d] port (module docstring)

    @property
    def Kp(self) -> np.ndarray:
        """K_p = ω_n² I (3 × 3)."""
        return self.natural_frequency**2 * np.eye(3)

    @property
    def Kd(self) -> np.ndarray:
        """K_d = 2 ω_n I (critically damped)."""
        return 2.0 * self.natural_frequency * np.eye(3)

    def MakeTrajectory(self, duration: float | None = None) -> Circle:
        """The desired circle, defined on [0, duration] (default: the config's duration)."""
        return Circle(self.center, self.radius, self.period, heading="tangent",
                      duration=self.duration if duration is None else duration)

    def AsScenario(self, duration: float | None = None) -> Scenario:
        """The same run as a plain-data :class:`~mm_drake.scenarios.scenario.Scenario` (for
        worker processes and campaigns)."""
        return Scenario(
            robot="pioneer", trajectory={"kind": "circle", "center": tuple(self.center),
                                         "radius": self.radius, "period": self.period,
                                         "heading": "tangent"},
            natural_frequency=self.natural_frequency, damping_ratio=1.0,
            null_space=self.null_space, null_space_damping=self.null_space_damping,
            manipulability_gain=self.manipulability_gain, q0=tuple(self.q0),
            eta0=tuple(self.eta0), integrator=self.integrator, accuracy=self.accuracy,
            duration=self.duration if duration is None else duration,
            log_period=self.log_period, desired_input=self.desired_input)

    def AsLemniscateScenario(self, duration: float | None = None) -> Scenario:
        """The Figure 2 run's robot, gains and options on a figure-eight (the lemniscate of
        Gerono, ``mm_drake.trajectories.Lemniscate``) of half-width ``radius`` about
        ``center``, one lap in two periods, the yaw along the tangent: the robot starts at rest
        with its arm at (0.25, −0.25) rad, its heading the path's at t = 0, and the end
        effector 0.1 m behind and 0.05 m to the right of the path's start, (+0.1, −0.05) m in
        W (``mm-drake simulate --trajectory lemniscate``)."""
        from mm_drake.trajectories import Lemniscate

        duration = self.duration if duration is None else duration
        options = {"center": tuple(self.center), "a": self.radius,
                   "period": 2.0 * self.period, "heading": "tangent"}
        r0 = Lemniscate(**options, duration=duration).value(0.0)[:, 0]
        q0 = np.array([0.0, 0.0, r0[2], 0.25, -0.25])
        q0[:2] += r0[:2] - PioneerCyton5Dof().model.CalcPosture(q0)[:2] + (0.1, -0.05)
        return replace(self.AsScenario(duration), trajectory={"kind": "lemniscate", **options},
                       q0=tuple(q0.tolist()))


#: The scenario as used for the figures and the benchmark.
PAPER_EXAMPLE = PaperExampleConfig()


def BuildPaperExample(config: PaperExampleConfig = PAPER_EXAMPLE, duration: float | None = None,
                      robot: Robot | None = None, **kwargs) -> ClosedLoop:
    """The scenario's closed loop (``BuildClosedLoop``; ``kwargs`` go to it, e.g.
    ``controller_dynamics`` or ``log_period``) on the paper's robot (or ``robot``, another
    ``PioneerCyton5Dof``, e.g. with the modified DH table)."""
    robot = PioneerCyton5Dof() if robot is None else robot
    options = dict(null_space=config.null_space, null_space_damping=config.null_space_damping,
                   manipulability_gain=config.manipulability_gain,
                   log_period=config.log_period, desired_input=config.desired_input)
    options.update(kwargs)
    return BuildClosedLoop(robot, config.MakeTrajectory(duration), config.Kp, config.Kd,
                           **options)


@dataclass
class PaperExampleRun:
    """What :func:`RunPaperExample` produced."""

    config: PaperExampleConfig
    closed_loop: ClosedLoop
    result: SimulationResult
    files: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)


class ExampleConfig(Protocol):
    """What :func:`SimulateExample` reads of an example's config (``PaperExampleConfig``,
    ``TiagoExampleConfig``)."""

    duration: float  # s
    q0: tuple
    eta0: tuple
    integrator: str
    accuracy: float


def SimulateExample(config: ExampleConfig, build: Callable[[float], ClosedLoop],
                    out_dir: str | os.PathLike[str], name: str,
                    duration: float | None = None, *, integrator: str | None = None,
                    accuracy: float | None = None,
                    progress: Callable[[float, float], object] | None = None,
                    figures: bool = True, save_data: bool = True,
                    ) -> tuple[Path, ClosedLoop, SimulationResult, list[Path]]:
    """What :func:`RunPaperExample` and ``RunTiagoExample`` share: creates ``out_dir``,
    simulates the closed loop ``build(span)`` (its trajectory defined on [0, span],
    span = max(duration, config.duration)) for ``duration`` from the config's q0, η0 with its
    integrator and accuracy (or ``integrator``, ``accuracy``), and writes ``<name>.npz`` and
    ``<name>.csv`` (``save_data``) and the paper's figures (``figures``,
    ``mm_drake.analysis.plots.WritePaperFigures``) into it.

    Returns:
        (the output folder, the closed loop, the result, the files written).

    Raises:
        ValueError: ``duration`` not finite and > 0 s.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    duration = config.duration if duration is None else float(duration)
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration must be finite and > 0 s; got {duration!r}")
    closed_loop = build(max(duration, config.duration))
    result = Simulate(closed_loop, duration, q0=config.q0, eta0=config.eta0,
                      integrator=integrator or config.integrator,
                      accuracy=accuracy or config.accuracy, progress=progress)
    files = []
    if save_data:
        files.append(result.SaveNpz(out / f"{name}.npz"))
        files.append(result.SaveCsv(out / f"{name}.csv"))
    if figures:
        from mm_drake.analysis.plots import WritePaperFigures

        files += WritePaperFigures(result, out, damping_threshold=(
            closed_loop.controller.singularity_damping.threshold))
    return out, closed_loop, result, files


def RunPaperExample(out_dir: str | os.PathLike[str], duration: float | None = None, *,
                    config: PaperExampleConfig = PAPER_EXAMPLE, integrator: str | None = None,
                    accuracy: float | None = None,
                    progress: Callable[[float, float], object] | None = None,
                    figures: bool = True, save_data: bool = True) -> PaperExampleRun:
    """Simulates the Figure 2 scenario and writes its figures (PNG and SVG) and logs.

    Args:
        out_dir: the output folder (created).
        duration: simulated time [s] (default the config's 20 s; shorter for quick runs).
        config: the scenario.
        integrator, accuracy: override the config's.
        progress: ``callback(t, duration)`` after every step.
        figures: write the figures (``mm_drake.analysis.plots.WritePaperFigures``).
        save_data: write ``paper_example.npz`` and ``paper_example.csv``.

    Returns:
        A :class:`PaperExampleRun` with the result, the written files and a summary.
    """
    _, closed_loop, result, files = SimulateExample(
        config, lambda span: BuildPaperExample(config, duration=span), out_dir, "paper_example",
        duration, integrator=integrator, accuracy=accuracy, progress=progress, figures=figures,
        save_data=save_data)
    return PaperExampleRun(config=config, closed_loop=closed_loop, result=result, files=files,
                           summary=Summarize(result, closed_loop.model,
                                             closed_loop.robot))
