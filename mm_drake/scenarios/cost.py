"""What a scenario's simulation costs before it runs: the derivative evaluations Drake's
runge_kutta3 needs for a continuous law's closed loop (:func:`EstimateEvaluations`, from the
task's error modes), and whether the gains, not the duration, set that cost
(:func:`ScenarioEvaluationCost`, :meth:`EvaluationCost.Stiff`): what ``mm-drake simulate``
warns of before a stiff run, and the budget its ``--max-evaluations`` defaults to."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import numpy.typing as npt

    from mm_drake.kinematics.model import MobileManipulatorModel
    from mm_drake.scenarios.scenario import Scenario

__all__ = ["DEFAULT_MAX_EVALUATIONS", "EstimateEvaluations", "EvaluationCost",
           "ScenarioEvaluationCost"]

#: The default budget of derivative evaluations of a run (``mm-drake simulate
#: --max-evaluations``): about 75 times what the whole 20 s Figure 2 run needs (6 639) and some
#: tens of seconds of work (benchmarks/bench_closed_loop.py gives the cost per evaluation); a
#: stiff closed loop (large gains) stops there with a one-line error instead of running on for
#: minutes.
DEFAULT_MAX_EVALUATIONS = 500_000
#: :meth:`EvaluationCost.Stiff`: an estimate at least this large, and more than
#: :data:`STIFF_OVER_LOGGED` times what the logs alone need, is set by the gains.
STIFF_EVALUATIONS = 100_000
#: See :data:`STIFF_EVALUATIONS`.
STIFF_OVER_LOGGED = 10


def EstimateEvaluations(eigenvalues: npt.ArrayLike, duration: float, accuracy: float,
                        log_period: float) -> float:
    """A rough count of the derivative evaluations runge_kutta3 needs (within a factor ~2 on
    the Figure 2 run and on gains up to K_p = 1e6): three per step, the steps the most of

    - one per log sample (the loggers end a step at every sample);
    - the explicit scheme's stability limit, |λ| h < 1.7 for the fastest error mode;
    - resolving each error mode λ while it is above the accuracy: c (1e-6/accuracy)^(1/3)
      steps per cycle (2π/|λ| s) for min(duration, ln(1/accuracy)/σ) s, σ = -Re λ its decay,
      c = 900 + 500 √(1 − ζ²) (1400 for an oscillating mode, 900 for a critically damped one;
      ζ = σ/|λ|), fitted to runge_kutta3 runs of the paper's robot.

    Measured against estimated: 6 639 / 6 000 (Figure 2, 20 s), 1.6e6 / 1.3e6 (K_p = 1e6,
    K_d = 4, 2 s), 28 000 / 33 000 (K_p = 1e4, K_d = 4, 0.5 s), 4 100 / 5 900 (K_p = 1e4,
    K_d = 200, 0.5 s).
    """
    rates = np.abs(eigenvalues)
    steps = [duration / log_period, duration * float(np.max(rates)) / 1.7]
    scale = (1e-6 / accuracy) ** (1.0 / 3.0)
    for lam in eigenvalues:
        sigma = max(-float(lam.real), 1e-12)
        zeta = min(1.0, sigma / abs(lam))
        per_cycle = (900.0 + 500.0 * math.sqrt(1.0 - zeta**2)) * scale
        persists = min(duration, math.log(1.0 / accuracy) / sigma)
        steps.append(abs(lam) * persists / (2 * math.pi) * per_cycle)
    return 3.0 * max(steps)


@dataclass(frozen=True)
class EvaluationCost:
    """The estimated cost of a continuous law's run (:func:`ScenarioEvaluationCost`).

    Attributes:
        estimate: the derivative evaluations the run needs (:func:`EstimateEvaluations`).
        logged: what the logs alone need: three evaluations per log sample.
        fastest_rate: |λ| of the fastest error mode [rad/s].
        natural_frequency: ω_n = √(largest eigenvalue of K_p) [rad/s].
        damping_ratio: ζ = -Re λ / |λ| of the fastest error mode.
        duration: the run's duration [s].
        log_period: the logs' period [s].
    """

    estimate: float
    logged: float
    fastest_rate: float
    natural_frequency: float
    damping_ratio: float
    duration: float
    log_period: float

    def Stiff(self, max_evaluations: float) -> bool:
        """Whether the gains, not the duration, set the cost: more evaluations than
        ``max_evaluations``, or many more than the logs alone need."""
        return self.estimate > max_evaluations or (
            self.estimate >= STIFF_EVALUATIONS and self.estimate > STIFF_OVER_LOGGED * self.logged)


def ScenarioEvaluationCost(model: MobileManipulatorModel,
                           scenario: Scenario) -> EvaluationCost | None:
    """The cost of ``scenario``'s run on ``model`` (its gains, duration, accuracy and log period),
    or None for a discrete controller (the QP, a sampled law: the integrator stops at every
    update anyway) or a run without logs."""
    from mm_drake.control.gains import PredictedTaskEigenvalues, ValidateGain

    if scenario.controller != "analytic" or scenario.control_period is not None:
        return None
    if scenario.log_period is None:
        return None
    p = model.num_task_coordinates()
    Kp, Kd = scenario.Gains()
    Kp, Kd = ValidateGain("Kp", Kp, p), ValidateGain("Kd", Kd, p)
    eigenvalues = PredictedTaskEigenvalues(Kp, Kd)
    fastest = eigenvalues[int(np.argmax(np.abs(eigenvalues)))]
    return EvaluationCost(
        estimate=EstimateEvaluations(eigenvalues, scenario.duration, scenario.accuracy,
                                     scenario.log_period),
        logged=3.0 * scenario.duration / scenario.log_period,
        fastest_rate=float(abs(fastest)),
        natural_frequency=math.sqrt(float(np.max(np.linalg.eigvalsh(Kp)))),
        damping_ratio=-float(fastest.real) / abs(fastest),
        duration=scenario.duration, log_period=scenario.log_period)
