"""Tip-over in the comparison of the ideal model with its contact twin: the ideal base never
tips (its planar joint holds it), so the comparison says in words when a real one would (the
ideal run's zero-moment point outside the support polygon) and when the twin's did (its base
leaning past 10°, a driven wheel losing contact)."""

import warnings

import numpy as np
import pytest

from mm_drake.contact.compare import TIP_ANGLE, ComparePhysics
from mm_drake.contact.scenarios import CircleScenario
from mm_drake.contact.twin import ContactParameters
from mm_drake.robots import Tiago

ARM = (0.35, 0.2, -0.3, -1.2, 1.8, -1.5, 0.8, 0.0)  # torso up: a high centre of mass


@pytest.fixture(scope="module")
def tiago_wheels():
    return Tiago(wheel_level=True)


def _Stance(robot, speed, radius, mu):
    scenario = CircleScenario(robot, radius=radius, speed=speed, ramp_time=1.0, duration=3.0,
                              arm_posture=ARM)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        comparison = ComparePhysics(robot, scenario, ContactParameters(mu=mu),
                                    null_space="damping", max_wall_time=120)
    return comparison, comparison.Summary()["stance"]


def test_a_tight_fast_circle_tips_the_twin_and_the_comparison_says_so(tiago_wheels):
    """1.5 m/s on a 0.4 m circle (5.6 m/s² lateral) on a grippy floor: the ideal run's ZMP
    leaves the support polygon (by about a metre), the twin's base leans past 10° and its wheels
    lose contact; the statement says all three."""
    comparison, stance = _Stance(tiago_wheels, 1.5, 0.4, 1.5)
    assert not stance["stayed_on_its_wheels"]
    assert stance["zmp_outside_at"] is not None and stance["zmp_margin_min"] < -0.1
    assert stance["twin_tipped_at"] is not None and stance["twin_tilt_max"] > TIP_ANGLE
    assert any(at is not None for at in stance["wheel_lift_off_at"])
    for words in ("zero-moment point leaves the support polygon", "the twin's base tipped",
                  "lost contact"):
        assert words in stance["statement"], stance["statement"]
    # The tilt against Drake's RotationMatrix of the twin's logged base quaternion.
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix

    start = comparison.contact.stats["base_positions_start"]
    tilts = []
    for wxyz in comparison.contact.plant_positions[:, start:start + 4]:
        R = RotationMatrix(Quaternion(wxyz / np.linalg.norm(wxyz))).matrix()
        tilts.append(np.arccos(np.clip(R[2, 2], -1.0, 1.0)))
    assert max(tilts) == pytest.approx(stance["twin_tilt_max"], abs=1e-9)


def test_a_slow_circle_stays_on_its_wheels(tiago_wheels):
    _, stance = _Stance(tiago_wheels, 0.3, 1.5, 1.0)
    assert stance["stayed_on_its_wheels"]
    assert stance["zmp_margin_min"] > 0.05 and stance["twin_tilt_max"] < 0.01
    assert stance["statement"].startswith("the robot stayed on its wheels")
