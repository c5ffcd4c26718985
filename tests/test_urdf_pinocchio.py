"""The robot's URDF read by a second, independent parser: Pinocchio (``pip install pin``), whose
URDF reader is urdfdom, the one ROS uses.

urdfdom holds the file to the URDF specification (e.g. it refuses a prismatic or revolute joint
without ``<limit effort velocity>``), and Pinocchio's kinematics and composite-rigid-body
algorithm share no code with Drake's: equal joints, end-effector poses and mass matrices D(q) are
an independent check of both the file and of mm_drake's Drake bridge.

Pinocchio writes a URDF ``continuous`` joint as a unit-circle joint (JointModelRUBZ): two
positions (cos θ, sin θ) and one velocity θ̇, so its q has nq = 8 entries for Drake's 5 while
the velocities agree (nv = 5, the same order).

Tolerances: as in test_urdf_and_multibody.py, the compared quantities are a few dozen
floating-point operations on numbers of order 1-10, so 1e-12 (relative to the largest entry)
leaves three orders of margin over round-off.
"""

import math

import numpy as np
import pinocchio
import pytest
from test_urdf_and_multibody import LIMITS, MASSES, RTOL, TOTAL_MASS, _RandomQ, _RandomQdot

from mm_drake.dynamics.multibody import MultibodyDynamics
from mm_drake.dynamics.multibody_plant import LoadMobileManipulatorPlant
from mm_drake.robots.pioneer_cyton import (
    PIONEER_CYTON_5DOF_END_EFFECTOR as END_EFFECTOR_FRAME_NAME,
)
from mm_drake.robots.pioneer_cyton import PIONEER_CYTON_5DOF_JOINT_NAMES, PIONEER_CYTON_5DOF_URDF

# Pinocchio's joint models for [base_x, base_y, base_yaw, joint4, joint5].
JOINT_MODELS = ("JointModelPX", "JointModelPY", "JointModelRUBZ", "JointModelRUBZ",
                "JointModelRUBZ")


@pytest.fixture(scope="module")
def model():
    return pinocchio.buildModelFromUrdf(str(PIONEER_CYTON_5DOF_URDF))


@pytest.fixture(scope="module")
def dynamics():
    return MultibodyDynamics(LoadMobileManipulatorPlant(PIONEER_CYTON_5DOF_URDF))


def _PinocchioQ(model, q):
    """Drake's q (one angle per revolute joint) as Pinocchio's (cos, sin) for the continuous
    joints; prismatic joints keep their one coordinate."""
    q_pin = np.empty(model.nq)
    for i, name in enumerate(PIONEER_CYTON_5DOF_JOINT_NAMES):
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 1:
            q_pin[joint.idx_q] = q[i]
        else:
            q_pin[joint.idx_q:joint.idx_q + 2] = (math.cos(q[i]), math.sin(q[i]))
    return q_pin


def test_pinocchio_reads_the_urdf(model):
    assert model.name == "pioneer_cyton_5dof"
    assert tuple(model.names)[1:] == PIONEER_CYTON_5DOF_JOINT_NAMES  # [0] is the universe.
    assert tuple(j.shortname() for j in model.joints[1:]) == JOINT_MODELS
    assert (model.nq, model.nv) == (8, 5)
    # The velocities are Drake's, in the same order; the positions interleave (cos, sin) pairs.
    assert [j.idx_v for j in model.joints[1:]] == [0, 1, 2, 3, 4]
    assert [j.idx_q for j in model.joints[1:]] == [0, 1, 2, 4, 6]
    # The <limit>s as urdfdom reads them (the continuous joints' (cos, sin) stay unbounded).
    velocity = [LIMITS[name][2] for name in PIONEER_CYTON_5DOF_JOINT_NAMES]
    effort = [LIMITS[name][3] for name in PIONEER_CYTON_5DOF_JOINT_NAMES]
    np.testing.assert_array_equal(model.velocityLimit, velocity)
    np.testing.assert_array_equal(model.effortLimit, effort)
    np.testing.assert_array_equal(model.lowerPositionLimit[:2], [-1000.0, -1000.0])
    np.testing.assert_array_equal(model.upperPositionLimit[:2], [1000.0, 1000.0])
    # Masses: the moving links' inertias (pinocchio appends a fixed child's inertia to its parent,
    # and the massless virtual links add nothing).
    assert pinocchio.computeTotalMass(model) == pytest.approx(TOTAL_MASS, rel=RTOL)
    for joint_name, link in (("base_yaw", "base_link"), ("joint4", "link4"), ("joint5", "link5")):
        assert model.inertias[model.getJointId(joint_name)].mass == pytest.approx(
            MASSES[link], rel=RTOL)
    assert model.existFrame(END_EFFECTOR_FRAME_NAME)


def test_urdfdom_refuses_a_prismatic_joint_without_limits(tmp_path):
    # Positive control for the check above: the same file without base_x's <limit> is invalid
    # for urdfdom (Drake alone would accept it).
    text = PIONEER_CYTON_5DOF_URDF.read_text()
    limit = '<limit lower="-1000" upper="1000" effort="60" velocity="1.2"/>'
    start = text.index('<joint name="base_x"')
    position = text.index(limit, start)
    path = tmp_path / "no_limit.urdf"
    path.write_text(text[:position] + text[position + len(limit):])
    with pytest.raises(ValueError, match="does not contain a valid URDF model"):
        pinocchio.buildModelFromUrdf(str(path))
    LoadMobileManipulatorPlant(path)


def test_end_effector_pose_equals_drake(model, dynamics):
    data = model.createData()
    frame_id = model.getFrameId(END_EFFECTOR_FRAME_NAME)
    rng = np.random.default_rng(31)
    for q in _RandomQ(rng):
        pinocchio.framesForwardKinematics(model, data, _PinocchioQ(model, q))
        X_WE_pin = data.oMf[frame_id]
        X_WE = dynamics.CalcFramePose(q, END_EFFECTOR_FRAME_NAME)
        np.testing.assert_allclose(X_WE_pin.translation, X_WE.translation(), rtol=0, atol=RTOL)
        np.testing.assert_allclose(X_WE_pin.rotation, X_WE.rotation().matrix(), rtol=0,
                                   atol=RTOL)


def test_mass_matrix_equals_drake(model, dynamics):
    data = model.createData()
    rng = np.random.default_rng(32)
    for q in _RandomQ(rng):
        # crba fills only the upper triangle of D; the strict lower part is left as it was.
        upper = np.triu(pinocchio.crba(model, data, _PinocchioQ(model, q)))
        D_pin = upper + np.triu(upper, 1).T
        D = dynamics.CalcMassMatrix(q)
        np.testing.assert_allclose(D_pin, D, rtol=0, atol=RTOL * np.abs(D).max())


def test_bias_term_equals_drake(model, dynamics):
    # Pinocchio's C(q, qdot) qdot + g(q) (recursive Newton-Euler with zero acceleration) against
    # Drake's bias term and g (zero here: every motion is horizontal).
    data = model.createData()
    rng = np.random.default_rng(33)
    for q, qdot in zip(_RandomQ(rng, 50), _RandomQdot(rng, 50), strict=True):
        h_pin = pinocchio.nonLinearEffects(model, data, _PinocchioQ(model, q), qdot)
        h = dynamics.CalcBiasTerm(q, qdot) + dynamics.CalcGravity(q)
        scale = np.abs(dynamics.CalcMassMatrix(q)).max() * max(np.abs(qdot).max() ** 2, 1.0)
        np.testing.assert_allclose(h_pin, h, rtol=0, atol=RTOL * scale)
