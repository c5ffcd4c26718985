"""The ideal nonholonomic model against contact physics, on the same scenario.

:func:`ComparePhysics` runs the wheel-level ideal closed loop (``BuildClosedLoop`` /
``Simulate``: the rolling constraints hold exactly) and the contact twin's
(:func:`~mm_drake.contact.closed_loop.BuildContactClosedLoop`: the floor's friction makes the
wheels roll, or not) from the same start, with the same controller and desired posture, and
measures where the ideal model stops holding (:meth:`PhysicsComparison.Summary`):

- the end effector's tracking error in each;
- the *prediction error* of the ideal model: the distance between the two end effectors over
  time, its largest value as a percentage of the distance the ideal end effector travels; the
  ideal model "holds" while that stays within :data:`BREAK_THRESHOLD_PERCENT` (1 %);
- the base path: the distance between the two bases' reference points, likewise against the
  distance the ideal base travels, and the heading difference. (A redundant robot whose
  controller leaves its self-motion free, ``null_space="damping"``, can drift along it in
  either run without the task noticing: then the base gap measures that drift too.)
- each wheel's lateral and longitudinal slip velocity in the twin (and the discrete plant's
  artefact, about v·ω·dt, for comparison);
- λ against the contact: the ideal run's lateral force λ_lat and each wheel's traction against
  the twin's contact forces, and the ideal model's λ at the twin's own state and τ;
- odometry drift: the base pose dead-reckoned from the twin's wheel angles (the unicycle,
  exact arcs between samples) against its true pose;
- the friction budget: the largest horizontal acceleration the floor can give the base,
  μ g × (the share of the weight on the driven wheels, measured from the twin's normal forces),
  against the ideal base's peak √(a_long² + a_lat²).

Units are SI; percentages are of the distance the ideal base travels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.contact.closed_loop import (
    BuildContactClosedLoop,
    ContactResult,
    SimulateContact,
)
from mm_drake.contact.scenarios import ComparisonScenario
from mm_drake.contact.twin import GRAVITY, ContactParameters
from mm_drake.systems.closed_loop import BuildClosedLoop, Simulate, SimulationResult
from mm_drake.systems.run_metrics import QpSummary

if TYPE_CHECKING:
    import numpy.typing as npt

    from mm_drake.dynamics.limits import ActuatorLimits
    from mm_drake.kinematics.wheel_base import DifferentialDriveWheelBase
    from mm_drake.robots.robot import Robot

__all__ = ["BREAK_THRESHOLD_PERCENT", "ComparePhysics", "LIFT_OFF_FRACTION", "Odometry",
           "PhysicsComparison", "SLIP_THRESHOLD", "TIP_ANGLE"]

#: The ideal model "holds" while its end effector stays within this percentage of the distance
#: it travels from the twin's.
BREAK_THRESHOLD_PERCENT = 1.0
#: The twin's base has tipped when its vertical axis leans more than this [rad] (10°).
TIP_ANGLE = math.radians(10.0)
#: A driven wheel has lifted off when its normal force falls below this fraction of its share
#: of the weight at the start.
LIFT_OFF_FRACTION = 0.02

#: The wheels "roll" while their lateral slip speed [m/s] stays within this, beyond the discrete
#: plant's artefact v·ω·dt: 1 mm/s moves a base sideways by 1 cm over a 10 s run.
SLIP_THRESHOLD = 1e-3


def Odometry(base: DifferentialDriveWheelBase, q0: npt.ArrayLike,
             wheel_angles: npt.ArrayLike) -> np.ndarray:
    """The base poses (N, 3: x, y, φ) dead-reckoned from wheel angles (N, 2: left, right)
    sampled along a run, from the pose ``q0[:3]``: the axle midpoint moves Δs = r (s_L Δθ_L +
    s_R Δθ_R) / 2 along the heading at the step's mid angle while the heading turns
    Δφ = r (s_R Δθ_R − s_L Δθ_L) / 2b; the reference point is ``reference_offset`` ahead."""
    r, b, d = base.wheel_radius, 0.5 * base.track, base.reference_offset
    sL, sR = base.wheel_signs
    wheel_angles = np.asarray(wheel_angles, dtype=float)
    dL = np.diff(wheel_angles[:, 0]) * sL
    dR = np.diff(wheel_angles[:, 1]) * sR
    ds = 0.5 * r * (dL + dR)
    dphi = 0.5 * r * (dR - dL) / b
    phi = q0[2] + np.concatenate([[0.0], np.cumsum(dphi)])
    mid = phi[:-1] + 0.5 * dphi
    ax = q0[0] - d * math.cos(q0[2]) + np.concatenate([[0.0], np.cumsum(ds * np.cos(mid))])
    ay = q0[1] - d * math.sin(q0[2]) + np.concatenate([[0.0], np.cumsum(ds * np.sin(mid))])
    return np.stack([ax + d * np.cos(phi), ay + d * np.sin(phi), phi], axis=1)


def _BaseVelocities(model, eta):
    """(v, φ̇) of the axle midpoint from the wheel rates."""
    T = np.array(model.base.WheelRatesToBaseVelocity())
    return (T @ eta[:, :2].T).T


@dataclass
class PhysicsComparison:
    """The two runs of :func:`ComparePhysics` and what they were run with."""

    robot: object
    scenario: ComparisonScenario
    parameters: ContactParameters
    ideal: SimulationResult
    contact: ContactResult

    def CommonTimes(self) -> tuple[np.ndarray, np.ndarray]:
        """Indices (ideal, contact) of the samples at the same times."""
        ti = np.round(self.ideal.times / self.contact.stats["log_period"]).astype(int)
        tc = np.round(self.contact.times / self.contact.stats["log_period"]).astype(int)
        common, ii, ic = np.intersect1d(ti, tc, return_indices=True)
        return ii, ic

    def Series(self) -> dict:
        """Every compared signal on the common samples (arrays; see the module docstring)."""
        model = self.robot.model
        ii, ic = self.CommonTimes()
        ideal, contact = self.ideal, self.contact
        t = ideal.times[ii]
        qi, qc = ideal.q[ii], contact.q[ic]
        phi_c = np.unwrap(qc[:, 2])
        # Put the twin's heading on the ideal's branch at the start (both start at q0).
        phi_c += 2 * np.pi * np.round((qi[0, 2] - phi_c[0]) / (2 * np.pi))
        base_gap = np.hypot(qc[:, 0] - qi[:, 0], qc[:, 1] - qi[:, 1])
        step = np.hypot(np.diff(qi[:, 0]), np.diff(qi[:, 1]))
        distance = np.concatenate([[0.0], np.cumsum(step)])
        position = [i for i, a in enumerate(model.task.angular) if not a]
        ri, rc = ideal.r[ii][:, position], contact.r[ic][:, position]
        ee_gap = np.linalg.norm(rc - ri, axis=1)
        ee_distance = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ri, axis=0),
                                                                      axis=1))])
        odometry = Odometry(model.base, self.scenario.q0, qc[:, -2:])
        odometry_gap = np.hypot(odometry[:, 0] - qc[:, 0], odometry[:, 1] - qc[:, 1])
        v_phidot = _BaseVelocities(model, ideal.eta[ii])
        v, phidot = v_phidot[:, 0], v_phidot[:, 1]
        a_long = np.gradient(v, t) if len(t) > 1 else np.zeros_like(v)
        a_lat = v * phidot
        vc = _BaseVelocities(model, contact.eta[ic])
        normal_wheels = contact.Wheel(0, "force_normal") + contact.Wheel(1, "force_normal")
        normal_total = normal_wheels + contact.caster_normal
        with np.errstate(invalid="ignore", divide="ignore"):
            share = np.where(normal_total > 0, normal_wheels / normal_total, np.nan)[ic]
        return {
            "t": t, "q_ideal": qi, "q_contact": qc, "phi_contact": phi_c,
            "base_gap": base_gap, "heading_gap": phi_c - qi[:, 2], "distance": distance,
            "ee_gap": ee_gap, "ee_distance": ee_distance,
            "ee_error_ideal": np.linalg.norm(ideal.posture_error[ii][:, position], axis=1),
            "ee_error_contact": np.linalg.norm(contact.posture_error[ic][:, position], axis=1),
            "r_ideal": ideal.r[ii], "r_contact": contact.r[ic], "r_d": ideal.r_d[ii],
            "slip_lateral": np.stack([contact.Wheel(s, "slip_lateral")[ic] for s in (0, 1)], 1),
            "slip_longitudinal": np.stack([contact.Wheel(s, "slip_longitudinal")[ic]
                                           for s in (0, 1)], 1),
            "slip_artefact": np.abs(vc[:, 0] * vc[:, 1]) * self.parameters.time_step,
            "lambda_ideal": ideal.lambda_[ii],
            "lambda_model_at_contact": contact.lambda_model[ic],
            "force_lateral_contact": (contact.Wheel(0, "force_lateral")
                                      + contact.Wheel(1, "force_lateral"))[ic],
            "force_traction_contact": np.stack([contact.Wheel(s, "force_traction")[ic]
                                                for s in (0, 1)], 1),
            "odometry": odometry, "odometry_gap": odometry_gap,
            "odometry_heading_gap": odometry[:, 2] - phi_c,
            "a_long": a_long, "a_lat": a_lat, "a_combined": np.hypot(a_long, a_lat),
            "wheel_share": share,
        }

    def Stance(self) -> dict:
        """Whether the robot stayed on its wheels, in numbers and in words: the ideal run's
        support margins (its centre of mass and zero-moment point against the base's support
        polygon, ``SimulationResult.support_margin``/``zmp_margin``: the ideal model never
        tips, this says where a real base would), the twin's largest tilt of its base's
        vertical axis, and when each driven wheel lost contact (its normal force below
        :data:`LIFT_OFF_FRACTION` of its share at the start). ``statement`` says it in words."""
        ideal, contact = self.ideal, self.contact
        words = []
        out = {"com_margin_min": None, "zmp_margin_min": None, "zmp_outside_at": None}
        for key, margin in (("com", ideal.support_margin), ("zmp", ideal.zmp_margin)):
            if margin is None:
                continue
            margin = np.asarray(margin, dtype=float)
            out[f"{key}_margin_min"] = float(np.nanmin(margin))
            outside = np.flatnonzero(margin < 0.0)
            if key == "zmp" and len(outside):
                out["zmp_outside_at"] = float(ideal.times[outside[0]])
                words.append(f"in the ideal run the zero-moment point leaves the support polygon "
                             f"at t = {ideal.times[outside[0]]:.2f} s (by "
                             f"{-np.nanmin(margin):.3f} m): a real base would lift a contact")
            if key == "com" and len(outside):
                words.append(f"in the ideal run the centre of mass is outside the support "
                             f"polygon from t = {ideal.times[outside[0]]:.2f} s: a real base "
                             f"would tip even at rest")
        if ideal.support_margin is None:
            words.append("the robot's description gives no support polygon (no round ground "
                         "contacts): the ideal run's stance is not checked")
        start = int(contact.stats.get("base_positions_start", 0))
        quaternion = contact.plant_positions[:, start:start + 4]  # the free base's w, x, y, z
        # (Drake's discrete plant does not renormalize it: ~1e-3 after a few seconds.)
        quaternion = quaternion / np.linalg.norm(quaternion, axis=1, keepdims=True)
        up = 1.0 - 2.0 * (quaternion[:, 1] ** 2 + quaternion[:, 2] ** 2)  # R_WB[2, 2]
        tilt = np.arccos(np.clip(up, -1.0, 1.0))
        out["twin_tilt_max"] = float(np.max(tilt))
        tipped = np.flatnonzero(tilt > TIP_ANGLE)
        out["twin_tipped_at"] = float(contact.times[tipped[0]]) if len(tipped) else None
        if len(tipped):
            words.append(f"the twin's base tipped: it leaned past {math.degrees(TIP_ANGLE):.0f}° "
                         f"at t = {contact.times[tipped[0]]:.2f} s (largest "
                         f"{math.degrees(np.max(tilt)):.0f}°)")
        lifted = []
        for side, name in ((0, "left"), (1, "right")):
            normal = contact.Wheel(side, "force_normal")
            start = float(np.median(normal[:max(1, min(len(normal), 10))]))
            off = np.flatnonzero(normal < LIFT_OFF_FRACTION * max(start, 1e-9))
            at = float(contact.times[off[0]]) if len(off) else None
            lifted.append(at)
            if at is not None:
                words.append(f"the twin's {name} wheel lost contact at t = {at:.2f} s")
        out["wheel_lift_off_at"] = lifted
        out["stayed_on_its_wheels"] = bool(not len(tipped) and not any(
            at is not None for at in lifted))
        if not words:
            words.append("the robot stayed on its wheels: the ideal run's zero-moment point "
                         "stayed inside the support polygon and the twin's wheels kept contact")
        out["statement"] = "; ".join(words)
        return out

    def Summary(self) -> dict:
        """The comparison's numbers (JSON-ready; see the module docstring)."""
        s = self.Series()
        distance = float(s["distance"][-1])
        pct = 100.0 / distance if distance > 0 else float("nan")
        share = float(np.nanmedian(s["wheel_share"]))
        budget = self.parameters.mu * GRAVITY * share
        peak = float(np.max(s["a_combined"]))
        rms = lambda x: float(np.sqrt(np.mean(np.square(x))))  # noqa: E731
        lam_lat = s["lambda_ideal"][:, 0]
        lat = s["force_lateral_contact"]
        ee_distance = float(s["ee_distance"][-1])
        ee_gap_pct = 100.0 * float(np.max(s["ee_gap"])) / ee_distance if ee_distance > 0 \
            else float("nan")
        return {
            "robot": self.robot.name,
            "mu": self.parameters.mu,
            "duration": float(s["t"][-1]),
            "distance_travelled": distance,
            "end_effector_distance_travelled": ee_distance,
            "prediction_error": {
                "end_effector_max": float(np.max(s["ee_gap"])),
                "end_effector_max_percent_of_distance": ee_gap_pct,
                "base_max": float(np.max(s["base_gap"])),
                "base_final": float(s["base_gap"][-1]),
                "base_max_percent_of_distance": float(np.max(s["base_gap"])) * pct,
                "heading_max": float(np.max(np.abs(s["heading_gap"]))),
            },
            "ideal_model_holds": bool(ee_gap_pct <= BREAK_THRESHOLD_PERCENT),
            "tracking_error": {
                "ideal_max": float(np.max(s["ee_error_ideal"])),
                "contact_max": float(np.max(s["ee_error_contact"])),
                "ideal_final": float(s["ee_error_ideal"][-1]),
                "contact_final": float(s["ee_error_contact"][-1]),
            },
            "slip": {
                "wheels_roll": bool(np.max(np.abs(s["slip_lateral"]))
                                    <= SLIP_THRESHOLD + float(np.max(s["slip_artefact"]))),
                "threshold": SLIP_THRESHOLD,
                "lateral_max": np.max(np.abs(s["slip_lateral"]), axis=0).tolist(),
                "lateral_rms": [rms(x) for x in s["slip_lateral"].T],
                "longitudinal_max": np.max(np.abs(s["slip_longitudinal"]), axis=0).tolist(),
                "discrete_artefact_max": float(np.max(s["slip_artefact"])),
            },
            "lateral_force": {
                "lambda_ideal_rms": rms(lam_lat),
                "contact_rms": rms(lat),
                "ideal_minus_contact_rms": rms(lam_lat - lat),
                "model_at_contact_minus_contact_rms": rms(
                    s["lambda_model_at_contact"][:, 0] - lat),
            },
            "traction": {
                "lambda_ideal_rms": [rms(x) for x in s["lambda_ideal"][:, 1:].T],
                "contact_rms": [rms(x) for x in s["force_traction_contact"].T],
                "model_at_contact_minus_contact_rms": [
                    rms(a - b) for a, b in zip(s["lambda_model_at_contact"][:, 1:].T,
                                               s["force_traction_contact"].T)],
            },
            "odometry_drift": {
                "position_final": float(s["odometry_gap"][-1]),
                "position_final_percent_of_distance": float(s["odometry_gap"][-1]) * pct,
                "heading_final": float(s["odometry_heading_gap"][-1]),
            },
            "friction_budget": {
                "wheel_weight_share": share,
                "budget": budget,
                "peak_base_acceleration": peak,
                "peak_longitudinal": float(np.max(np.abs(s["a_long"]))),
                "peak_lateral": float(np.max(np.abs(s["a_lat"]))),
                "peak_over_budget": peak / budget if budget > 0 else float("inf"),
            },
            "cost": {
                "ideal_wall_time": float(self.ideal.stats["wall_time"]),
                "contact_wall_time": float(self.contact.stats["wall_time"]),
                "contact_real_time_factor": float(self.contact.stats["real_time_factor"]),
                "contact_over_ideal": float(self.contact.stats["wall_time"]
                                            / max(self.ideal.stats["wall_time"], 1e-12)),
            },
            "stance": self.Stance(),
            "controller": self.ideal.stats.get("controller", "analytic"),
            "qp": QpSummary(self.ideal),
            "contact_parameters": self.parameters.AsDict(),
            # The ramped circle's numbers (None for another trajectory, e.g. a scenario file's).
            "scenario": {"trajectory": repr(self.scenario.trajectory),
                         **{key: getattr(self.scenario.trajectory, key, None)
                            for key in ("radius", "speed", "ramp_time")},
                         "Kp": self.scenario.Kp, "Kd": self.scenario.Kd},
        }


def ComparePhysics(robot: Robot, scenario: ComparisonScenario,
                   parameters: ContactParameters | None = None, *,
                   actuator_limits: ActuatorLimits | bool | None = None,
                   integrator: str = "runge_kutta3", accuracy: float = 1e-6,
                   max_wall_time: float | None = None,
                   **controller_options) -> PhysicsComparison:
    """Runs ``scenario`` on the ideal wheel-level model and on its contact twin (see the
    module docstring); returns the :class:`PhysicsComparison`."""
    parameters = parameters or ContactParameters()
    log_period = 0.01 if parameters.time_step <= 0.01 else parameters.time_step
    steps = round(log_period / parameters.time_step)
    log_period = steps * parameters.time_step
    options = dict(controller_options, actuator_limits=actuator_limits)
    ideal_loop = BuildClosedLoop(robot, scenario.trajectory, scenario.Kp, scenario.Kd,
                                 log_period=log_period, **options)
    ideal = Simulate(ideal_loop, scenario.duration, q0=scenario.q0, integrator=integrator,
                     accuracy=accuracy, max_wall_time=max_wall_time)
    contact_loop = BuildContactClosedLoop(robot, scenario.trajectory, scenario.Kp, scenario.Kd,
                                          parameters=parameters, log_period=log_period,
                                          **options)
    contact = SimulateContact(contact_loop, scenario.duration, q0=scenario.q0,
                              max_wall_time=max_wall_time)
    return PhysicsComparison(robot=robot, scenario=scenario, parameters=parameters,
                             ideal=ideal, contact=contact)
