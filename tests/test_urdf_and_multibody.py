"""The URDF of the paper's robot in Drake's MultibodyPlant, and mm_drake.dynamics.multibody.

Independent checks: the closed-form kinematics of the planar arm (p_WE_W, yaw, its derivative),
the Lagrangian identity C qdot = Ddot qdot - 1/2 d(qdot^T D qdot)/dq from AutoDiffXd, Drake's own
kinetic energy, and the box formula for the documented inertias. A second URDF parser
(Pinocchio) checks the same file in test_urdf_pinocchio.py.

Tolerances: every compared quantity is a few dozen floating-point operations on numbers of
order 1-10 (|q| <= 2 pi, masses <= 11 kg), so round-off is ~1e-15 relative; 1e-12 leaves three
orders of margin and still catches any modelling error (the smallest physical term compared,
an inertia of ~3e-4 kg m^2, is eight orders larger).
"""

import contextlib
import logging
import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.multibody.plant import MultibodyPlant_
from pydrake.symbolic import Expression
from pydrake.systems.framework import DiagramBuilder

from mm_drake.dynamics.multibody import MultibodyDynamics
from mm_drake.dynamics.multibody_plant import (
    AddMobileManipulatorToBuilder,
    LoadMobileManipulatorPlant,
    ValidateMobileManipulatorPlant,
)
from mm_drake.robots.pioneer_cyton import (
    PIONEER_CYTON_5DOF_END_EFFECTOR,
    PIONEER_CYTON_5DOF_JOINT_NAMES,
    PIONEER_CYTON_5DOF_URDF,
)

URDF = PIONEER_CYTON_5DOF_URDF
END_EFFECTOR_FRAME_NAME = PIONEER_CYTON_5DOF_END_EFFECTOR

# The robot's documented numbers (the header of mm_drake/robots/pioneer_cyton_5dof.urdf).
A4, A5, H3 = 0.150, 0.168, 0.237  # DH a4, a5, d3 [m]
BODY_SIZE = (0.455, 0.381, 0.237)  # Pioneer 3-DX envelope [m]
MASSES = {"base_link": 9.0, "link4": 1.2, "link5": 0.8}  # [kg]
TOTAL_MASS = 11.0  # [kg] = 9.0 + 1.2 + 0.8
P_BoBcm_B = {"base_link": (-0.045, 0.0, 0.1185), "link4": (0.075, 0.0, 0.0),
             "link5": (0.084, 0.0, 0.0)}  # [m]
LINK_SECTION = 0.05  # arm links' square cross-section [m]
RTOL = 1e-12
NUM_SAMPLES = 200
# The URDF's <limit>s, documented in its header: (lower, upper, velocity, effort) per joint.
LIMITS = {
    "base_x": (-1000.0, 1000.0, 1.2, 60.0),
    "base_y": (-1000.0, 1000.0, 1.2, 60.0),
    "base_yaw": (-math.inf, math.inf, 5.236, 10.0),
    "joint4": (-math.inf, math.inf, 5.76, 2.5),
    "joint5": (-math.inf, math.inf, 5.76, 2.5),
}


def _RandomQ(rng, size=NUM_SAMPLES):
    """q = [x, y, phi, theta4, theta5]: positions within 5 m, angles within two turns."""
    xy = rng.uniform(-5.0, 5.0, (size, 2))
    angles = rng.uniform(-2 * np.pi, 2 * np.pi, (size, 3))
    return np.hstack((xy, angles))


def _RandomQdot(rng, size=NUM_SAMPLES):
    """Velocities up to the P3-DX's 1.2 m/s top speed and ~3 rad/s."""
    return np.hstack((rng.uniform(-1.2, 1.2, (size, 2)), rng.uniform(-3.0, 3.0, (size, 3))))


def _BoxInertia(mass, a, b, c):
    """Central inertia of a uniform a x b x c box (edges along x, y, z)."""
    return mass / 12.0 * np.diag([b**2 + c**2, a**2 + c**2, a**2 + b**2])


@contextlib.contextmanager
def _CapturedDrakeLog(level=logging.WARNING):
    """Collects the records that pydrake forwards from Drake's C++ log to the 'drake' logger."""
    records = []

    class _Collect(logging.Handler):
        def emit(self, record):
            records.append(record)

    logger = logging.getLogger("drake")
    handler = _Collect(level=level)
    old_level = logger.level
    logger.addHandler(handler)
    if logger.getEffectiveLevel() > level:
        logger.setLevel(level)  # pydrake syncs Drake's spdlog level with this.
    try:
        yield records
    finally:
        logger.removeHandler(handler)
        logger.setLevel(old_level)


@pytest.fixture(scope="module")
def plant():
    return LoadMobileManipulatorPlant(URDF)


@pytest.fixture(scope="module")
def dynamics(plant):
    return MultibodyDynamics(plant, end_effector=END_EFFECTOR_FRAME_NAME)


@pytest.fixture(scope="module")
def dynamics_ad(dynamics):
    return dynamics.ToAutoDiffXd()


@pytest.fixture(scope="module")
def urdf_text():
    return URDF.read_text()


# --- Loading ------------------------------------------------------------------------------


def test_urdf_ships_inside_the_package():
    import mm_drake.robots

    path = URDF
    assert path.is_absolute() and path.is_file()
    assert path.parent == Path(mm_drake.robots.__file__).resolve().parent


def test_urdf_loads_without_any_warning():
    # Visual geometry is parsed only with a SceneGraph, so load both ways; strict parsing turns
    # any parser warning into an error on top of the log check.
    with _CapturedDrakeLog() as records:
        LoadMobileManipulatorPlant(URDF, strict_parsing=True)
        builder = DiagramBuilder()
        plant, scene_graph, _ = AddMobileManipulatorToBuilder(builder, URDF, strict_parsing=True)
        builder.Build()
        LoadMobileManipulatorPlant(URDF)  # And the default, non-strict parse.
    assert [r.getMessage() for r in records] == []


def test_log_capture_sees_drake_warnings(tmp_path, urdf_text):
    # Positive control for the check above: a URDF "floating" joint makes Drake's parser warn
    # (and leave the link free, which the validation then rejects).
    path = tmp_path / "floating.urdf"
    path.write_text(urdf_text.replace('name="joint5" type="continuous"',
                                      'name="joint5" type="floating"'))
    with _CapturedDrakeLog() as records:
        with pytest.raises(ValueError, match=r"'link5' is of type 'quaternion_floating'"):
            LoadMobileManipulatorPlant(path)
    assert any("floating" in r.getMessage() for r in records)


def test_builder_variant_registers_visuals():
    builder = DiagramBuilder()
    plant, scene_graph, model_instance = AddMobileManipulatorToBuilder(builder, URDF)
    assert plant.is_finalized()
    assert plant.GetModelInstanceName(model_instance) == "pioneer_cyton_5dof"
    # body, 2 drive wheels, caster, 2 joint housings, 2 link bodies, tip marker.
    assert scene_graph.model_inspector().num_geometries() == 9
    diagram = builder.Build()
    diagram.CreateDefaultContext()


def test_builder_variant_without_finalize():
    builder = DiagramBuilder()
    plant, _, _ = AddMobileManipulatorToBuilder(builder, URDF, finalize=False)
    assert not plant.is_finalized()
    with pytest.raises(ValueError, match="finalized"):
        ValidateMobileManipulatorPlant(plant)
    plant.Finalize()
    ValidateMobileManipulatorPlant(plant)


def test_discrete_plant_loads():
    plant = LoadMobileManipulatorPlant(URDF, time_step=1e-3)
    assert plant.time_step() == 1e-3
    with pytest.raises(ValueError, match="time_step"):
        LoadMobileManipulatorPlant(URDF, time_step=-1.0)


def test_joint_names_order_and_types(plant, dynamics):
    assert plant.num_positions() == plant.num_velocities() == 5
    assert plant.num_actuators() == 0
    types = ("prismatic", "prismatic", "revolute", "revolute", "revolute")
    for i, (name, type_name) in enumerate(zip(PIONEER_CYTON_5DOF_JOINT_NAMES, types, strict=True)):
        joint = plant.GetJointByName(name)
        assert joint.type_name() == type_name
        assert joint.position_start() == joint.velocity_start() == i
        # The URDF's <limit>s as Drake reads them (no actuators, so no effort limit in Drake).
        lower, upper, velocity, _ = LIMITS[name]
        assert joint.position_lower_limits() == [lower]
        assert joint.position_upper_limits() == [upper]
        assert joint.velocity_upper_limits() == [velocity]
        assert joint.velocity_lower_limits() == [-velocity]
    np.testing.assert_array_equal(plant.GetJointByName("base_x").translation_axis(), [1, 0, 0])
    np.testing.assert_array_equal(plant.GetJointByName("base_y").translation_axis(), [0, 1, 0])
    for name in ("base_yaw", "joint4", "joint5"):
        np.testing.assert_array_equal(plant.GetJointByName(name).revolute_axis(), [0, 0, 1])
    assert plant.GetJointByName("end_effector_weld").type_name() == "weld"
    assert dynamics.joint_names == PIONEER_CYTON_5DOF_JOINT_NAMES


def test_masses_centres_of_mass_and_inertias(plant):
    context = plant.CreateDefaultContext()
    assert plant.CalcTotalMass(context) == pytest.approx(TOTAL_MASS, rel=RTOL)
    assert sum(MASSES.values()) == pytest.approx(TOTAL_MASS, rel=RTOL)
    for name in ("base_x", "base_y", "end_effector"):
        assert plant.GetBodyByName(name).default_mass() == 0.0
    central = {
        "base_link": _BoxInertia(MASSES["base_link"], *BODY_SIZE),
        "link4": _BoxInertia(MASSES["link4"], A4, LINK_SECTION, LINK_SECTION),
        "link5": _BoxInertia(MASSES["link5"], A5, LINK_SECTION, LINK_SECTION),
    }
    for name, mass in MASSES.items():
        body = plant.GetBodyByName(name)
        M_BBo_B = body.CalcSpatialInertiaInBodyFrame(context)
        assert M_BBo_B.get_mass() == pytest.approx(mass, rel=RTOL)
        np.testing.assert_allclose(M_BBo_B.get_com(), P_BoBcm_B[name], rtol=0, atol=1e-15)
        I_BBcm_B = M_BBo_B.Shift(M_BBo_B.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        np.testing.assert_allclose(I_BBcm_B, central[name], rtol=RTOL, atol=1e-15)


# --- Dynamics ---------------------------------------------------------------------------------


def test_mass_matrix_symmetric_positive_definite(dynamics):
    rng = np.random.default_rng(1)
    for q in _RandomQ(rng):
        D = dynamics.CalcMassMatrix(q)
        assert D.shape == (5, 5)
        np.testing.assert_allclose(D, D.T, rtol=0, atol=RTOL * np.abs(D).max())
        np.linalg.cholesky(D)  # Raises unless positive definite.
        # The smallest eigenvalue over 20000 seeded samples is 1.7e-3 kg m^2 (set by link 5's
        # ~2e-3 kg m^2 about joint 5); 1e-3 would catch a massless or near-singular link.
        assert np.linalg.eigvalsh(D)[0] > 1e-3


def test_translational_block_is_total_mass(dynamics):
    rng = np.random.default_rng(2)
    for q in _RandomQ(rng):
        D = dynamics.CalcMassMatrix(q)
        np.testing.assert_allclose(D[:2, :2], TOTAL_MASS * np.eye(2), rtol=0,
                                   atol=RTOL * TOTAL_MASS)
        # D depends on neither x nor y (the floor is homogeneous).
        q_shifted = q + np.array([1.7, -2.3, 0.0, 0.0, 0.0])
        np.testing.assert_allclose(dynamics.CalcMassMatrix(q_shifted), D, rtol=0,
                                   atol=RTOL * TOTAL_MASS)


def test_gravity_is_zero_on_a_horizontal_floor(dynamics):
    # Every joint axis is vertical or a horizontal translation: no motion changes the height of
    # any mass, so g(q) = dV/dq = 0. A sign or axis error would give ~m g0 ~ 100 N.
    rng = np.random.default_rng(3)
    for q in _RandomQ(rng):
        np.testing.assert_allclose(dynamics.CalcGravity(q), np.zeros(5), rtol=0, atol=RTOL)


def test_gravity_has_the_papers_sign(tmp_path):
    # A 2 kg mass on a vertical slider: V = m g0 z, so the paper's g = dV/dz = +m g0 (and
    # Drake's tau_g = -m g0). The independent check of g = -tau_g.
    path = tmp_path / "slider.urdf"
    path.write_text("""<?xml version="1.0"?>
<robot name="slider">
  <link name="world"/>
  <link name="mass">
    <inertial><mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="slider" type="prismatic">
    <parent link="world"/><child link="mass"/><axis xyz="0 0 1"/>
  </joint>
</robot>
""")
    plant = LoadMobileManipulatorPlant(path, expected_joint_names=("slider",))
    g0 = -plant.gravity_field().gravity_vector()[2]
    assert g0 == pytest.approx(9.81, rel=1e-3)
    slider = MultibodyDynamics(plant)
    np.testing.assert_allclose(slider.CalcGravity(np.array([0.3])), [2.0 * g0], rtol=RTOL)


def test_kinetic_energy_is_half_qdot_D_qdot(dynamics):
    rng = np.random.default_rng(4)
    for q, qdot in zip(_RandomQ(rng), _RandomQdot(rng), strict=True):
        D = dynamics.CalcMassMatrix(q)
        kinetic_energy = dynamics.CalcKineticEnergy(q, qdot)
        assert kinetic_energy == pytest.approx(0.5 * qdot @ D @ qdot, rel=RTOL)


def test_coriolis_term_from_autodiff_of_D(dynamics, dynamics_ad):
    # Lagrange: C(q, qdot) qdot = Ddot qdot - 1/2 d(qdot^T D qdot)/dq with
    # Ddot = sum_k dD/dq_k qdot_k. dD/dq_k comes from MultibodyPlant_[AutoDiffXd] (q seeded
    # with the identity), independent of Drake's recursive bias-term algorithm; a sign error
    # in either convention would double or cancel terms of order 1e-1 N.
    rng = np.random.default_rng(5)
    for q, qdot in zip(_RandomQ(rng, 50), _RandomQdot(rng, 50), strict=True):
        q_ad = InitializeAutoDiff(q).ravel()
        D_ad = dynamics_ad.CalcMassMatrix(q_ad)
        D = ExtractValue(D_ad)
        np.testing.assert_allclose(D, dynamics.CalcMassMatrix(q), rtol=0, atol=RTOL)
        dD_dq = ExtractGradient(D_ad.ravel()).reshape(5, 5, 5)  # [i, j, k] = dD_ij/dq_k
        Ddot = dD_dq @ qdot
        dT2_dq = np.einsum("i,ijk,j->k", qdot, dD_dq, qdot)
        Cqdot_expected = Ddot @ qdot - 0.5 * dT2_dq
        Cqdot = dynamics.CalcBiasTerm(q, qdot)
        scale = np.abs(D).max() * np.abs(qdot).max() ** 2
        np.testing.assert_allclose(Cqdot, Cqdot_expected, rtol=0, atol=RTOL * scale)
        # Hence the skew-symmetry of Ddot - 2C along qdot: qdot^T (Ddot - 2C) qdot = 0.
        assert abs(qdot @ Ddot @ qdot - 2.0 * qdot @ Cqdot) < RTOL * scale * np.abs(qdot).max()


def test_dynamics_terms_equal_the_separate_calls(dynamics):
    rng = np.random.default_rng(6)
    for q, qdot in zip(_RandomQ(rng, 20), _RandomQdot(rng, 20), strict=True):
        D, Cqdot, g = dynamics.CalcDynamicsTerms(q, qdot)
        np.testing.assert_array_equal(D, dynamics.CalcMassMatrix(q))
        np.testing.assert_array_equal(Cqdot, dynamics.CalcBiasTerm(q, qdot))
        np.testing.assert_array_equal(g, dynamics.CalcGravity(q))


def test_autodiff_wrapper(dynamics, dynamics_ad):
    assert isinstance(dynamics_ad.plant, MultibodyPlant_[AutoDiffXd])
    assert dynamics_ad.scalar_type is AutoDiffXd and dynamics.scalar_type is float
    q = np.array([0.4, -0.2, 0.7, -1.1, 0.5])
    qdot = np.array([0.3, 0.1, -0.5, 0.8, -0.2])
    D_ad, Cqdot_ad, g_ad = dynamics_ad.CalcDynamicsTerms(InitializeAutoDiff(q).ravel(), qdot)
    D, Cqdot, g = dynamics.CalcDynamicsTerms(q, qdot)
    np.testing.assert_allclose(ExtractValue(D_ad), D, rtol=0, atol=RTOL)
    np.testing.assert_allclose(ExtractValue(Cqdot_ad).ravel(), Cqdot, rtol=0, atol=RTOL)
    np.testing.assert_allclose(ExtractValue(g_ad).ravel(), g, rtol=0, atol=RTOL)
    with pytest.raises(ValueError, match=r"ToAutoDiffXd\(\) needs .*_\[float\]; this one holds"):
        dynamics_ad.ToAutoDiffXd()


# --- Kinematics -------------------------------------------------------------------------------


def _ClosedFormPose(q):
    """p_WE_W and yaw of E in closed form (the URDF's header)."""
    x, y, phi, th4, th5 = q
    p_WE_W = np.array([x + A4 * np.cos(phi + th4) + A5 * np.cos(phi + th4 + th5),
                       y + A4 * np.sin(phi + th4) + A5 * np.sin(phi + th4 + th5),
                       H3])
    return p_WE_W, phi + th4 + th5


def _ClosedFormJacobian(q):
    """Jq_V_WE_W = [w; v] rows, d/dqdot of E's spatial velocity, from d p_WE_W / dq."""
    _, _, phi, th4, th5 = q
    s4, c4 = np.sin(phi + th4), np.cos(phi + th4)
    s45, c45 = np.sin(phi + th4 + th5), np.cos(phi + th4 + th5)
    J = np.zeros((6, 5))
    J[2, 2:] = 1.0  # w_z = phidot + th4dot + th5dot
    J[3] = [1.0, 0.0, -A4 * s4 - A5 * s45, -A4 * s4 - A5 * s45, -A5 * s45]
    J[4] = [0.0, 1.0, A4 * c4 + A5 * c45, A4 * c4 + A5 * c45, A5 * c45]
    return J


def test_end_effector_pose_closed_form(dynamics):
    rng = np.random.default_rng(7)
    for q in _RandomQ(rng):
        X_WE = dynamics.CalcFramePose(q, END_EFFECTOR_FRAME_NAME)
        p_WE_W, yaw = _ClosedFormPose(q)
        np.testing.assert_allclose(X_WE.translation(), p_WE_W, rtol=0, atol=RTOL)
        R_WE = np.array([[np.cos(yaw), -np.sin(yaw), 0.0],
                         [np.sin(yaw), np.cos(yaw), 0.0],
                         [0.0, 0.0, 1.0]])
        np.testing.assert_allclose(X_WE.rotation().matrix(), R_WE, rtol=0, atol=RTOL)


def test_end_effector_jacobian_closed_form(dynamics):
    rng = np.random.default_rng(8)
    for q in _RandomQ(rng):
        Jq_V_WE_W = dynamics.CalcFrameJacobian(q)
        assert Jq_V_WE_W.shape == (6, 5)
        np.testing.assert_allclose(Jq_V_WE_W, _ClosedFormJacobian(q), rtol=0, atol=RTOL)


def test_end_effector_jacobian_equals_autodiff_of_pose(dynamics, dynamics_ad):
    # The translational rows are d p_WE_W / dq from AutoDiffXd, with no closed form involved.
    rng = np.random.default_rng(9)
    for q in _RandomQ(rng, 20):
        X_WE = dynamics_ad.CalcFramePose(InitializeAutoDiff(q).ravel())
        Jq_p_WE_W = ExtractGradient(X_WE.translation())
        np.testing.assert_allclose(dynamics.CalcFrameJacobian(q)[3:], Jq_p_WE_W, rtol=0,
                                   atol=RTOL)


def test_base_frame_pose(dynamics):
    q = np.array([1.0, -2.0, 0.3, 0.4, 0.5])
    X_WB = dynamics.CalcFramePose(q, "base_link")
    np.testing.assert_allclose(X_WB.translation(), [1.0, -2.0, 0.0], rtol=0, atol=RTOL)
    assert X_WB.rotation().ToAngleAxis().angle() == pytest.approx(0.3, rel=RTOL)


# --- Bad input --------------------------------------------------------------------------------


def test_malformed_urdf_file(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text('<robot name="broken"><link name="a"></robot>')
    with pytest.raises(ValueError, match=r"Could not parse the URDF .*broken\.urdf.*XML"):
        LoadMobileManipulatorPlant(path)
    with pytest.raises(ValueError, match=r"broken\.urdf"):
        AddMobileManipulatorToBuilder(DiagramBuilder(), path)


def test_malformed_attribute(tmp_path, urdf_text):
    path = tmp_path / "bad_box.urdf"
    path.write_text(urdf_text.replace('<box size="0.455 0.381 0.237"/>', '<box size="0.455"/>'))
    with pytest.raises(ValueError, match=r"bad_box\.urdf.*size"):
        AddMobileManipulatorToBuilder(DiagramBuilder(), path)


def test_missing_urdf_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere.urdf"):
        LoadMobileManipulatorPlant(tmp_path / "nowhere.urdf")


@pytest.mark.parametrize("joint_type, drake_type", [("ball", "ball_rpy"),
                                                     ("floating", "quaternion_floating")])
@pytest.mark.filterwarnings("ignore")
def test_multi_dof_joints_rejected(tmp_path, urdf_text, joint_type, drake_type):
    text = urdf_text.replace('<robot name="pioneer_cyton_5dof">',
                             '<robot name="pioneer_cyton_5dof" xmlns:drake="http://drake.mit.edu">')
    start = text.index('<joint name="joint5" type="continuous">')
    end = text.index("</joint>", start) + len("</joint>")
    text = text[:start] + (
        f'<drake:joint name="joint5" type="{joint_type}"><parent link="link4"/>'
        '<child link="link5"/><origin xyz="0.150 0 0"/><axis xyz="0 0 1"/></drake:joint>'
        if joint_type == "ball" else
        f'<joint name="joint5" type="{joint_type}"><parent link="link4"/>'
        '<child link="link5"/><origin xyz="0.150 0 0"/><axis xyz="0 0 1"/></joint>'
    ) + text[end:]
    path = tmp_path / f"{joint_type}.urdf"
    path.write_text(text)
    # Drake leaves a URDF "floating" link a free body, whose joint is named after the link.
    name = "joint5" if joint_type == "ball" else "link5"
    with pytest.raises(ValueError, match=rf"'{name}' is of type '{drake_type}'"):
        LoadMobileManipulatorPlant(path)


def test_planar_joint_is_accepted_and_named_by_coordinate(tmp_path, urdf_text):
    # A planar joint (x, y, θ) has q̇ = v, so it may carry a base's planar pose.
    text = urdf_text
    start = text.index('<joint name="joint5" type="continuous">')
    end = text.index("</joint>", start) + len("</joint>")
    text = text[:start] + (
        '<joint name="joint5" type="planar"><parent link="link4"/>'
        '<child link="link5"/><origin xyz="0.150 0 0"/><axis xyz="0 0 1"/></joint>'
    ) + text[end:]
    path = tmp_path / "planar.urdf"
    path.write_text(text)
    plant = LoadMobileManipulatorPlant(path)
    assert plant.num_positions() == plant.num_velocities() == 7
    names = MultibodyDynamics(plant).joint_names
    assert names[-3:] == ("joint5_x", "joint5_y", "joint5_theta"), names


def test_joint_order_checked(plant):
    with pytest.raises(ValueError, match=r"expected exactly \['base_y', 'base_x'"):
        ValidateMobileManipulatorPlant(plant, ("base_y", "base_x", "base_yaw", "joint4", "joint5"))
    with pytest.raises(ValueError, match="expected exactly"):
        ValidateMobileManipulatorPlant(plant, ("base_x", "base_y", "base_yaw", "joint4"))
    ValidateMobileManipulatorPlant(plant, None)  # Any order accepted.


def test_position_order_maps_the_model_q_to_the_plants(plant, dynamics):
    # A model whose q lists the plant's coordinates in another order: every quantity is the
    # plant's, permuted (D -> P D Pᵀ, J's columns, C q̇ and g's entries).
    order = [2, 0, 4, 1, 3]
    swapped = MultibodyDynamics(plant, end_effector=END_EFFECTOR_FRAME_NAME,
                                position_order=order)
    assert swapped.joint_names == tuple(PIONEER_CYTON_5DOF_JOINT_NAMES[i] for i in order)
    rng = np.random.default_rng(30)
    for q, qdot in zip(_RandomQ(rng, 20), _RandomQdot(rng, 20), strict=True):
        qs, qds = q[order], qdot[order]
        D, Cqdot, g = dynamics.CalcDynamicsTerms(q, qdot)
        D_s, Cqdot_s, g_s = swapped.CalcDynamicsTerms(qs, qds)
        np.testing.assert_array_equal(D_s, D[np.ix_(order, order)])
        np.testing.assert_array_equal(Cqdot_s, Cqdot[order])
        np.testing.assert_array_equal(g_s, g[order])
        np.testing.assert_array_equal(swapped.CalcFrameJacobian(qs),
                                      dynamics.CalcFrameJacobian(q)[:, order])
        np.testing.assert_array_equal(swapped.CalcFramePose(qs).GetAsMatrix4(),
                                      dynamics.CalcFramePose(q).GetAsMatrix4())
    for bad in ([0, 1, 2, 3], [0, 0, 1, 2, 3], [1, 2, 3, 4, 5]):
        with pytest.raises(ValueError, match="position_order must be a permutation"):
            MultibodyDynamics(plant, position_order=bad)


def test_wrong_plant_type():
    with pytest.raises(ValueError, match="MultibodyPlant_"):
        MultibodyDynamics("not a plant")


@pytest.mark.parametrize("q, message", [
    (np.zeros(4), r"q has shape \(4,\); expected \(5,\)"),
    (np.zeros((5, 1)), r"q has shape \(5, 1\); expected \(5,\)"),
    (np.array([0.0, np.nan, 0.0, 0.0, 0.0]), r"q must be finite"),
    (np.array([0.0, 0.0, np.inf, 0.0, 0.0]), r"q must be finite"),
    (["a", "b", "c", "d", "e"], r"q must be a vector of 5 floats"),
])
def test_bad_q_rejected(dynamics, q, message):
    with pytest.raises(ValueError, match=message):
        dynamics.CalcMassMatrix(q)
    with pytest.raises(ValueError, match=message):
        dynamics.CalcFramePose(q)
    with pytest.raises(ValueError, match=message):
        dynamics.CalcKineticEnergy(q, np.zeros(5))


def test_bad_qdot_and_frame_rejected(dynamics):
    q = np.zeros(5)
    with pytest.raises(ValueError, match=r"qdot has shape \(6,\); expected \(5,\)"):
        dynamics.CalcBiasTerm(q, np.zeros(6))
    with pytest.raises(ValueError, match="qdot must be finite"):
        dynamics.CalcBiasTerm(q, np.array([0.0, 0.0, 0.0, math.nan, 0.0]))
    # The hot call still checks shapes.
    with pytest.raises(ValueError, match=r"qdot has shape \(4,\)"):
        dynamics.CalcDynamicsTerms(q, np.zeros(4))
    with pytest.raises(ValueError, match=r"q has shape \(3,\)"):
        dynamics.CalcDynamicsTerms(np.zeros(3), q)
    with pytest.raises(ValueError, match=r"No frame named 'gripper'.*end_effector"):
        dynamics.CalcFrameJacobian(q, "gripper")


def test_bad_autodiff_input_rejected(dynamics_ad):
    q_ad = InitializeAutoDiff(np.array([0.0, 0.0, np.nan, 0.0, 0.0])).ravel()
    with pytest.raises(ValueError, match=r"q\[2\] must be finite"):
        dynamics_ad.CalcMassMatrix(q_ad)
    with pytest.raises(ValueError, match=r"q has shape \(4,\)"):
        dynamics_ad.CalcMassMatrix(InitializeAutoDiff(np.zeros(4)).ravel())
    with pytest.raises(ValueError, match=r"q\[0\] is a str"):
        dynamics_ad.CalcMassMatrix(np.array(["a", 0.0, 0.0, 0.0, 0.0], dtype=object))


# --- Additions for the dynamics (issue 3): inverse dynamics, mass scaling, symbolic plant --------


def test_inverse_dynamics_is_D_qddot_plus_bias(dynamics):
    rng = np.random.default_rng(21)
    for q, qdot, qddot in zip(_RandomQ(rng, 20), _RandomQdot(rng, 20), _RandomQdot(rng, 20)):
        D, Cqdot, g = dynamics.CalcDynamicsTerms(q, qdot)
        np.testing.assert_allclose(dynamics.CalcInverseDynamics(q, qdot, qddot),
                                   D @ qddot + Cqdot + g, rtol=0, atol=RTOL * 100)
    with pytest.raises(ValueError, match=r"qddot has shape \(4,\)"):
        dynamics.CalcInverseDynamics(q, qdot, np.zeros(4))


def test_scaled_masses_scale_D_and_bias(plant):
    """D and C qdot are linear in the masses and inertias (Drake scales a body's rotational
    inertia with its mass: SetMass keeps the unit inertia)."""
    nominal = MultibodyDynamics(plant)
    scaled = MultibodyDynamics(plant).ScaleMassesAndInertias(0.8)
    assert scaled.mass_scale == 0.8 and nominal.mass_scale == 1.0
    rng = np.random.default_rng(22)
    for q, qdot in zip(_RandomQ(rng, 20), _RandomQdot(rng, 20)):
        D0, C0, _ = nominal.CalcDynamicsTerms(q, qdot)
        D1, C1, _ = scaled.CalcDynamicsTerms(q, qdot)
        np.testing.assert_allclose(D1, 0.8 * D0, rtol=0, atol=RTOL)
        np.testing.assert_allclose(C1, 0.8 * C0, rtol=0, atol=RTOL * 100)
    # The plant's default context and other contexts are untouched.
    np.testing.assert_allclose(nominal.CalcMassMatrix(q), D0, rtol=0, atol=0)
    assert scaled.ToAutoDiffXd().mass_scale == 0.8
    symbolic = SymbolicDynamicsRefused(scaled.ToSymbolic)
    assert symbolic is True or symbolic.mass_scale == 0.8


def SymbolicDynamicsRefused(make):
    """Calls ``make()`` (a symbolic conversion). On drake 1.51 it must succeed (returns None);
    newer releases divide by every body's mass in the symbolic mass matrix, and then the
    conversion must refuse with the clear error naming the massless bodies (returns True)."""
    from importlib.metadata import version

    try:
        return make()
    except ValueError as err:
        major, minor = (int(v) for v in version("drake").split(".")[:2])
        assert (major, minor) > (1, 51), f"drake {version('drake')} should support it: {err}"
        assert "massless bodies (base_x, base_y, end_effector)" in str(err)
        return True


def test_symbolic_wrapper(dynamics):
    dynamics_sym = SymbolicDynamicsRefused(dynamics.ToSymbolic)
    if dynamics_sym is True:
        return
    assert dynamics_sym.scalar_type is Expression
    q = np.array([0.3, -0.2, 0.7, 1.1, -0.4])
    D_sym = dynamics_sym.CalcMassMatrix(q)
    D = dynamics.CalcMassMatrix(q)
    np.testing.assert_allclose(np.vectorize(lambda e: e.Evaluate())(D_sym), D, rtol=0, atol=RTOL)
    with pytest.raises(ValueError, match=r"q\[2\] must be finite"):
        dynamics_sym.CalcMassMatrix(np.array([0.0, 0.0, np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="needs a MultibodyDynamics on a MultibodyPlant_"):
        dynamics_sym.ToAutoDiffXd()
