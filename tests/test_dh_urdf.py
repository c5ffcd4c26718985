"""WriteUrdfFromDH: a DH table and its links' m, r, I written as a URDF, read back with FromUrdf.

Robots: the paper's (Table 1 in both conventions, with the masses and inertias of
pioneer_cyton_5dof.urdf's header expressed in the DH frames), an off-axis 3-link arm with twists
α ≠ 0, a joint offset and a rotated tool on a differential drive whose reference point is ahead
of the axle (standard DH), and a lift (prismatic) with two twisted revolute joints, one of them
bounded, on an omnidirectional base (modified DH).

References: the DH model itself (FK and J of E, A, S, B, Ḃη), Drake's plant of the written file
(CheckAgainstMultibodyPlant), D(q) summed link by link from the DH frames and the given masses
(m J_cᵀ J_c + J_ωᵀ R I Rᵀ J_ω, which never passes through the file), the shipped
pioneer_cyton_5dof.urdf's D and C q̇, and Pinocchio (urdfdom's reading, its FK and crba).

Tolerances: TOL = 1e-12 (mm_drake.analysis.verification.TOL_EXACT): two exact formulas on
lengths < 2 m and angles < π agree to a few hundred ulps; mass matrices to 1e-12 relative to
their largest entry (masses < 20 kg, inertias written with 17 significant digits).
"""

import math
import re
import textwrap
import types

import numpy as np
import pinocchio
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

import mm_drake
from mm_drake.analysis import verification as V
from mm_drake.description.read import ReadUrdfDescription, UrdfDescriptionFromString
from mm_drake.description.tree import JointLimits
from mm_drake.kinematics.bases import DifferentialDriveBase, OmnidirectionalBase
from mm_drake.kinematics.chain import MODIFIED, STANDARD, DHJoint, SerialChain
from mm_drake.kinematics.joint_chain import JointChain
from mm_drake.kinematics.model import MobileManipulatorModel
from mm_drake.robots import (
    FromUrdf,
    LinkMassProperties,
    PioneerCyton5Dof,
    WriteUrdfFromDH,
    dh_urdf,
)

TOL = V.TOL_EXACT
HALF_PI = math.pi / 2
END = "end_effector"


# ---- the robots ----------------------------------------------------------------------------
def _Box(m, size, r, rpy=(0.0, 0.0, 0.0)):
    """A uniform box turned by rpy in the DH frame: products of inertia where rpy ≠ 0."""
    box = LinkMassProperties.UniformBox(m, size, r)
    R = RollPitchYaw(*rpy).ToRotationMatrix().matrix()
    return LinkMassProperties(m, r, R @ box.I_matrix @ R.T)


# pioneer_cyton_5dof.urdf's header, in the URDF's link frames (which at q = 0 have the world's
# axes): (link, frame origin in W at q = 0, mass, centre of mass in the link frame, box size).
PIONEER_HEADER = (
    ("base_link", (0.0, 0.0, 0.0), 9.0, (-0.045, 0.0, 0.1185), (0.455, 0.381, 0.237)),
    ("link4", (0.0, 0.0, 0.237), 1.2, (0.075, 0.0, 0.0), (0.150, 0.05, 0.05)),
    ("link5", (0.150, 0.0, 0.237), 0.8, (0.084, 0.0, 0.0), (0.168, 0.05, 0.05)),
)


def _PioneerMasses(chain):
    """The header's masses and inertias in the chain's DH frames {3}, {4}, {5} (at q = 0 each
    URDF link frame has the world's axes, so r_i = R_Wiᵀ (p_WCm - p_Wi), I_i = R_Wiᵀ I R_Wi)."""
    out = [None, None]
    for (_, p_WL, m, p_LCm, size), i in zip(PIONEER_HEADER, (3, 4, 5), strict=True):
        X_Wi = chain.CalcFramePose(np.zeros(5), i)
        R = X_Wi.rotation().matrix()
        r = R.T @ (np.add(p_WL, p_LCm) - X_Wi.translation())
        I_W = LinkMassProperties.UniformBox(m, size).I_matrix
        out.append(LinkMassProperties(m, r, R.T @ I_W @ R))
    return out


def _OffAxisChain():
    rows = [
        DHJoint.Prismatic(alpha=-HALF_PI, name="x"),
        DHJoint.Prismatic(alpha=HALF_PI, theta=-HALF_PI, name="y"),
        DHJoint.Revolute(a=-0.05, d=0.3, alpha=HALF_PI, name="phi"),
        DHJoint.Revolute(a=0.2, alpha=HALF_PI, offset=0.1, name="j1"),
        DHJoint.Revolute(a=0.15, alpha=HALF_PI, d=0.02, name="j2"),
        DHJoint.Revolute(a=0.1, name="j3"),
    ]
    return SerialChain(rows, X_W0=RigidTransform(RotationMatrix.MakeYRotation(HALF_PI),
                                                 [0, 0, 0]),
                       X_nE=RigidTransform(RotationMatrix.MakeXRotation(0.3), [0.05, 0, 0.01]))


OFF_AXIS_MASSES = [
    None, None,
    _Box(12.0, (0.5, 0.4, 0.25), (0.02, -0.01, -0.15), rpy=(0.1, 0.2, 0.3)),
    _Box(1.5, (0.2, 0.06, 0.05), (-0.1, 0.01, 0.0), rpy=(0.0, 0.0, 0.2)),
    _Box(1.0, (0.15, 0.05, 0.05), (-0.07, 0.0, 0.01), rpy=(0.3, 0.0, 0.0)),
    LinkMassProperties(0.5, (-0.04, 0.01, 0.02), (0.0004, 0.0006, 0.0007, 1e-5, -2e-5, 3e-5)),
]


def _LiftChain():
    rows = [  # modified DH: (α_{i-1}, a_{i-1}, θ_i, d_i)
        DHJoint.Prismatic(name="x"),
        DHJoint.Prismatic(alpha=-HALF_PI, theta=-HALF_PI, name="y"),
        DHJoint.Revolute(alpha=HALF_PI, d=0.35, name="phi"),
        DHJoint.Prismatic(a=0.1, theta=0.2, offset=0.05, name="lift"),
        DHJoint.Revolute(alpha=HALF_PI, a=0.05, offset=0.3, name="shoulder"),
        DHJoint.Revolute(alpha=0.7, a=0.25, offset=-0.2, d=0.03, name="elbow"),
    ]
    return SerialChain(rows, convention=MODIFIED,
                       X_W0=RigidTransform(RotationMatrix.MakeYRotation(HALF_PI), [0, 0, 0]),
                       X_nE=RigidTransform(RollPitchYaw(0.1, -0.2, 0.3), [0.12, 0.0, 0.02]))


LIFT_MASSES = [
    None, None,
    _Box(18.0, (0.6, 0.5, 0.3), (0.0, 0.0, -0.2)),
    _Box(2.0, (0.1, 0.1, 0.4), (0.0, 0.0, -0.2), rpy=(0.0, 0.1, 0.0)),
    {"m": 1.1, "r": (0.12, 0.0, 0.0), "I": (0.0004, 0.006, 0.006)},
    types.SimpleNamespace(m=0.6, r=(0.1, 0.01, 0.0), I=np.diag([0.0002, 0.002, 0.0021])),
]
LIFT_LIMITS = {"lift": {"lower": -0.1, "upper": 0.4, "effort": 200.0, "velocity": 0.3},
               "shoulder": JointLimits(lower=-2.0, upper=2.0)}


def _PioneerCase(convention):
    chain = PioneerCyton5Dof(convention=convention).model.chain
    return dict(chain=chain, masses=_PioneerMasses(chain), base=DifferentialDriveBase(),
                task="planar_pose", options=dict(effort=2.5, velocity=5.76))


CASES = {
    "pioneer_standard": lambda: _PioneerCase(STANDARD),
    "pioneer_modified": lambda: _PioneerCase(MODIFIED),
    "off_axis": lambda: dict(chain=_OffAxisChain(), masses=OFF_AXIS_MASSES,
                             base=DifferentialDriveBase(reference_offset=0.1), task="position",
                             options=dict(effort=20.0, velocity=3.0)),
    "lift": lambda: dict(chain=_LiftChain(), masses=LIFT_MASSES, base=OmnidirectionalBase(),
                         task="position", options=dict(effort=20.0, velocity=3.0,
                                                       limits=LIFT_LIMITS)),
}


class Written:
    """A case: the DH model, the URDF written from it and the robot FromUrdf reads from it."""

    def __init__(self, key, folder):
        case = CASES[key]()
        self.key = key
        self.chain = case["chain"]
        self.masses = [LinkMassProperties.From(e) for e in case["masses"]]
        self.model = MobileManipulatorModel(self.chain, case["base"], task=case["task"])
        self.path = folder / f"{key}.urdf"
        self.text = WriteUrdfFromDH(self.chain, case["masses"], name=key, path=self.path,
                                    **case["options"])
        self.robot = FromUrdf(self.path, base=case["base"], end_effector=END,
                              task=case["task"])


@pytest.fixture(scope="module", params=sorted(CASES))
def written(request, tmp_path_factory):
    return Written(request.param, tmp_path_factory.mktemp(request.param))


@pytest.fixture(scope="module")
def pioneer(tmp_path_factory):
    return {c: Written(f"pioneer_{c}", tmp_path_factory.mktemp(c)) for c in (STANDARD, MODIFIED)}


# ---- the model read back equals the DH model --------------------------------------------------
def test_the_pioneer_masses_in_dh_frames():
    # The transformation into DH frames, checked by hand: standard DH frames {3}-{5} have the
    # world's axes at q = 0, frame {3} at the deck (0.237 m up), {4} and {5} at the distal
    # ends of links 4 and 5; modified DH frames {4}, {5} sit on the joint axes.
    standard = _PioneerMasses(PioneerCyton5Dof().model.chain)
    np.testing.assert_allclose(standard[2].r, (-0.045, 0.0, 0.1185 - 0.237), atol=1e-15)
    np.testing.assert_allclose(standard[3].r, (-0.075, 0.0, 0.0), atol=1e-15)
    np.testing.assert_allclose(standard[4].r, (-0.084, 0.0, 0.0), atol=1e-15)
    np.testing.assert_allclose(standard[2].I_matrix, np.diag([0.1509975, 0.1973955, 0.2641395]),
                               rtol=1e-14, atol=0)
    modified = _PioneerMasses(PioneerCyton5Dof(convention=MODIFIED).model.chain)
    np.testing.assert_allclose(modified[3].r, (0.075, 0.0, 0.0), atol=1e-15)
    np.testing.assert_allclose(modified[4].r, (0.084, 0.0, 0.0), atol=1e-15)
    np.testing.assert_allclose(modified[4].I_matrix, standard[4].I_matrix, rtol=0, atol=1e-18)


def test_model_read_back_equals_the_dh_model(written):
    dh, read = written.model, written.robot.model
    assert read.position_names()[3:] == dh.position_names()[3:]
    assert (read.num_positions(), read.num_actuators(), read.num_task_coordinates()) == \
        (dh.num_positions(), dh.num_actuators(), dh.num_task_coordinates())
    err = dict.fromkeys(("X_WE", "J", "A", "S", "Sdot", "B", "Bdot eta", "r"), 0.0)
    qs = V.RandomConfigurations(dh, 200, seed=40)
    etas = V.RandomActuatorVelocities(dh, 200, seed=41)
    for q, eta in zip(qs, etas, strict=True):
        pairs = {
            "X_WE": (dh.CalcEndEffectorPose(q).GetAsMatrix4(),
                     read.CalcEndEffectorPose(q).GetAsMatrix4()),
            "J": (dh.CalcJacobian(q), read.CalcJacobian(q)),
            "A": (dh.CalcA(q), read.CalcA(q)),
            "S": (dh.CalcS(q), read.CalcS(q)),
            "Sdot": (dh.CalcSdot(q, eta), read.CalcSdot(q, eta)),
            "B": (dh.CalcB(q), read.CalcB(q)),
            "Bdot eta": (dh.CalcBdotTimesEta(q, eta), read.CalcBdotTimesEta(q, eta)),
            "r": (dh.CalcPosture(q), read.CalcPosture(q)),
        }
        for key, (a, b) in pairs.items():
            assert a.shape == b.shape, key
            if a.size:  # A is n x 0 for an omnidirectional base
                err[key] = max(err[key], float(np.max(np.abs(a - b))))
    assert max(err.values()) < TOL, err


def test_plant_of_the_written_urdf_equals_the_dh_model(written):
    for r in V.CheckAgainstMultibodyPlant(written.robot, num=200, seed=42):
        assert r.max_error < TOL, r
    # And the DH model itself against that plant.
    plant = written.robot.MakeMultibodyDynamics()
    err = 0.0
    for q in V.RandomConfigurations(written.model, 200, seed=43):
        err = max(err, np.max(np.abs(written.model.CalcEndEffectorPose(q).GetAsMatrix4()
                                     - plant.CalcFramePose(q).GetAsMatrix4())),
                  np.max(np.abs(written.model.CalcJacobian(q) - plant.CalcFrameJacobian(q))))
    assert err < TOL


def _Skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _DHMassMatrix(chain, masses, q):
    """D(q) = Σ_i m_i J_ciᵀ J_ci + J_ωiᵀ R_Wi I_i R_Wiᵀ J_ωi, from the DH frames {i} and the
    mass properties as given in them (J_ci = J_vi - [R_Wi r_i]× J_ωi)."""
    n = chain.num_joints()
    D = np.zeros((n, n))
    for i, mass in enumerate(masses, start=1):
        if mass.IsMassless():
            continue
        R = chain.CalcFramePose(q, i).rotation().matrix()
        J = chain.CalcJacobian(q, i)
        Jw, Jv = J[:3], J[3:]
        Jc = Jv - _Skew(R @ np.array(mass.r)) @ Jw
        D += mass.m * Jc.T @ Jc + Jw.T @ (R @ mass.I_matrix @ R.T) @ Jw
    return D


def test_mass_matrix_equals_the_dh_links_summed(written):
    plant = written.robot.MakeMultibodyDynamics()
    err = 0.0
    for q in V.RandomConfigurations(written.model, 200, seed=44):
        D = plant.CalcMassMatrix(q)
        D_dh = _DHMassMatrix(written.chain, written.masses, q)
        err = max(err, np.max(np.abs(D - D_dh)) / np.max(np.abs(D_dh)))
        assert np.min(np.linalg.eigvalsh(D)) > 0.0
    assert err < TOL


@pytest.mark.parametrize("convention", [STANDARD, MODIFIED])
def test_pioneer_dynamics_equal_the_shipped_urdf(pioneer, convention):
    shipped = PioneerCyton5Dof(convention=convention).MakeMultibodyDynamics()
    ours = pioneer[convention].robot.MakeMultibodyDynamics()
    model = pioneer[convention].model
    err_D = err_C = err_g = 0.0
    qdots = np.random.default_rng(45).uniform(-1.0, 1.0, size=(200, 5))
    for q, qdot in zip(V.RandomConfigurations(model, 200, seed=46), qdots, strict=True):
        D = shipped.CalcMassMatrix(q)
        scale = np.max(np.abs(D))
        err_D = max(err_D, np.max(np.abs(ours.CalcMassMatrix(q) - D)) / scale)
        err_C = max(err_C, np.max(np.abs(ours.CalcBiasTerm(q, qdot)
                                         - shipped.CalcBiasTerm(q, qdot))) / scale)
        err_g = max(err_g, np.max(np.abs(ours.CalcGravity(q) - shipped.CalcGravity(q))))
    assert max(err_D, err_C) < TOL and err_g == 0.0, (err_D, err_C, err_g)


def test_pioneer_file_matches_the_shipped_one_link_by_link(pioneer):
    # The same frames, joints and inertials as the hand-written file (whose virtual base links
    # the planar joint replaces), for the standard reading of Table 1.
    ours = ReadUrdfDescription(pioneer[STANDARD].path)
    shipped = ReadUrdfDescription(PioneerCyton5Dof().urdf_path)
    for mine, theirs in (("base_link", "base_link"), ("link4", "link4"), ("link5", "link5")):
        a, b = ours.links[mine], shipped.links[theirs]
        assert a.mass == b.mass
        np.testing.assert_allclose(a.p_LCm, b.p_LCm, rtol=0, atol=1e-15)
        np.testing.assert_allclose(a.I_Cm_L, b.I_Cm_L, rtol=1e-14, atol=0)
    for mine, theirs in (("theta4", "joint4"), ("theta5", "joint5"), ("end_effector_joint",
                                                                     "end_effector_weld")):
        a, b = ours.joints[mine], shipped.joints[theirs]
        assert (a.type, a.xyz, a.rpy) == (b.type, b.xyz, b.rpy)
        if a.type != "fixed":
            assert a.unit_axis == b.unit_axis and a.limits == b.limits
    assert ours.root_link == "base_link"
    assert set(ours.links) == {"base_link", "link4", "link5", "end_effector"}


# ---- other parsers -----------------------------------------------------------------------------
def _PlanarRoot():
    """Pinocchio's root joint with Drake's planar coordinates: q = v's integral = (x, y, φ)."""
    root = pinocchio.JointModelComposite()
    for joint in (pinocchio.JointModelPX(), pinocchio.JointModelPY(), pinocchio.JointModelRZ()):
        root.addJoint(joint)
    return root


def _PinocchioQ(model, q):
    out = list(q[:3])
    for i, joint in enumerate(model.joints[2:], start=3):
        out += [math.cos(q[i]), math.sin(q[i])] if joint.nq == 2 else [q[i]]
    return np.array(out)


def test_pinocchio_reads_the_file_and_agrees_with_drake(written):
    # urdfdom's reading as it stands (the root link fixed to the world): every joint and limit.
    fixed = pinocchio.buildModelFromUrdf(str(written.path))
    arm = written.chain.joint_names()[3:]
    assert tuple(fixed.names)[1:] == arm
    assert fixed.existFrame(END)
    # (The fixed root link's inertia goes to Pinocchio's universe, which the total leaves out.)
    arm_mass = sum(m.m for m in written.masses[3:])
    assert pinocchio.computeTotalMass(fixed) == pytest.approx(arm_mass, rel=1e-14)
    # With a planar root joint: FK of E and the crba's D(q) against Drake's plant.
    model = pinocchio.buildModelFromUrdf(str(written.path), _PlanarRoot())
    assert model.nv == written.model.num_positions()
    total = sum(m.m for m in written.masses)
    assert pinocchio.computeTotalMass(model) == pytest.approx(total, rel=1e-14)
    data = model.createData()
    frame = model.getFrameId(END)
    plant = written.robot.MakeMultibodyDynamics()
    err_X = err_D = 0.0
    for q in V.RandomConfigurations(written.model, 100, seed=47):
        q_pin = _PinocchioQ(model, q)
        pinocchio.framesForwardKinematics(model, data, q_pin)
        X = plant.CalcFramePose(q)
        err_X = max(err_X, np.max(np.abs(data.oMf[frame].homogeneous - X.GetAsMatrix4())))
        upper = np.triu(pinocchio.crba(model, data, q_pin))
        D_pin = upper + np.triu(upper, 1).T
        D = plant.CalcMassMatrix(q)
        err_D = max(err_D, np.max(np.abs(D_pin - D)) / np.max(np.abs(D)))
    assert max(err_X, err_D) < TOL, (err_X, err_D)


def test_drake_strict_parsing_raises_no_warning(written, caplog):
    with caplog.at_level("WARNING", logger="drake"):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        parser = Parser(plant)
        parser.SetStrictParsing()
        parser.AddModels(str(written.path))  # the root link a free body: Drake's reading
        plant.Finalize()
        assert scene_graph.model_inspector().num_geometries() > 0
        written.robot.AddToBuilder(DiagramBuilder())
    assert [r.getMessage() for r in caplog.records] == []


def test_strict_parsing_would_catch_a_warning(tmp_path, caplog):
    # Positive control for the test above: an element Drake ignores with a warning.
    case = CASES["off_axis"]()
    text = WriteUrdfFromDH(case["chain"], case["masses"], name="w", **case["options"])
    text = text.replace('<axis xyz="0 0 1" />',
                        '<axis xyz="0 0 1" /><safety_controller k_velocity="1" />', 1)
    path = tmp_path / "warns.urdf"
    path.write_text(text)
    parser = Parser(AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.0)[0])
    parser.SetStrictParsing()
    with pytest.raises(RuntimeError, match="safety_controller"):
        parser.AddModels(str(path))
    with caplog.at_level("WARNING", logger="drake"):
        Parser(AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.0)[0]).AddModels(str(path))
    assert any("safety_controller" in r.getMessage() for r in caplog.records)


# ---- what the file holds --------------------------------------------------------------------
def test_joint_types_and_limits(pioneer, tmp_path):
    shipped = ReadUrdfDescription(PioneerCyton5Dof().urdf_path)
    ours = ReadUrdfDescription(pioneer[STANDARD].path)
    assert ours.joints["theta4"].limits == shipped.joints["joint4"].limits
    lift = Written("lift", tmp_path)
    description = ReadUrdfDescription(lift.path)
    types_ = {name: j.type for name, j in description.joints.items()}
    assert types_ == {"lift": "prismatic", "shoulder": "revolute", "elbow": "continuous",
                      "end_effector_joint": "fixed"}
    assert description.joints["lift"].limits == JointLimits(-0.1, 0.4, 200.0, 0.3)
    assert description.joints["shoulder"].limits == JointLimits(-2.0, 2.0, 20.0, 3.0)
    assert description.joints["elbow"].limits == JointLimits(None, None, 20.0, 3.0)
    # Drake reads the ranges into the plant (in the model's q order: x, y, φ, lift, ...).
    plant = lift.robot.MakeMultibodyPlant()
    order = lift.robot.PlantPositionOrder(plant)
    lower = plant.GetPositionLowerLimits()[order]
    upper = plant.GetPositionUpperLimits()[order]
    np.testing.assert_array_equal(lower[3:], [-0.1, -2.0, -np.inf])
    np.testing.assert_array_equal(upper[3:], [0.4, 2.0, np.inf])


@pytest.mark.parametrize("geometry, visuals, collisions", [
    # 15 visuals: 7 segments, 3 joint housings, 4 inertia boxes, the marker at E; the
    # segments and boxes also as collision geometry.
    (None, 0, 0), ("visual", 15, 0), ("visual_and_collision", 15, 11)])
def test_geometry_options(geometry, visuals, collisions):
    case = CASES["off_axis"]()
    text = WriteUrdfFromDH(case["chain"], case["masses"], name="g", geometry=geometry,
                           **case["options"])
    description = UrdfDescriptionFromString(text)
    count_v = sum(len(link.visuals) for link in description.links.values())
    count_c = sum(len(link.collisions) for link in description.links.values())
    assert (count_v, count_c) == (visuals, collisions)
    if geometry is not None:
        # The base's equivalent-inertia box has the base's box sizes back (12 kg, 0.5 x 0.4 x
        # 0.25 m), turned with it.
        box = [g for g in description.links["base_link"].visuals if g.kind == "box"][0]
        assert sorted(box.size) == pytest.approx([0.25, 0.4, 0.5], rel=1e-9)


def test_path_is_written_and_its_folder_checked(tmp_path):
    case = CASES["lift"]()
    path = tmp_path / "lift.urdf"
    text = WriteUrdfFromDH(case["chain"], case["masses"], name="lift", path=path,
                           **case["options"])
    assert path.read_text() == text and text.startswith('<?xml version="1.0"?>\n<robot')
    with pytest.raises(ValueError, match="folder .* does not exist"):
        WriteUrdfFromDH(case["chain"], case["masses"], name="lift",
                        path=tmp_path / "nowhere" / "lift.urdf", **case["options"])


def test_the_file_documents_the_table_and_the_masses(pioneer):
    text = pioneer[MODIFIED].text
    assert "from a modified DH" in text and "convention: modified" in text
    assert "DH link 4 (joint 'theta4') as given, in DH frame {4}: m = 1.2 kg" in text
    assert "--" not in text.replace("<!--", "").replace("-->", "")


def test_mass_properties_inputs():
    full = np.array([[1.0, 0.1, 0.2], [0.1, 2.0, 0.3], [0.2, 0.3, 2.5]])
    # Corke's order (Ixx, Iyy, Izz, Ixy, Iyz, Ixz).
    corke = LinkMassProperties(2.0, (0, 0, 0), (1.0, 2.0, 2.5, 0.1, 0.3, 0.2))
    np.testing.assert_array_equal(corke.I_matrix, full)
    np.testing.assert_array_equal(LinkMassProperties(1.0, I=(1.0, 2.0, 2.5)).I_matrix,
                                  np.diag([1.0, 2.0, 2.5]))
    box = LinkMassProperties.UniformBox(12.0, (1.0, 2.0, 3.0), r=(0.1, 0.2, 0.3))
    np.testing.assert_allclose(box.I_matrix, np.diag([13.0, 10.0, 5.0]), rtol=1e-15)
    assert box.r == (0.1, 0.2, 0.3) and not box.IsMassless()
    assert LinkMassProperties(0.0).IsMassless()
    rtb_link = types.SimpleNamespace(m=2.0, r=[0, 0, 0], I=full, qlim=None)
    assert LinkMassProperties.From(rtb_link) == corke
    assert LinkMassProperties.From({"m": 2.0, "I": full}) == corke
    assert LinkMassProperties.From(None) == LinkMassProperties(0.0)
    assert LinkMassProperties.From(corke) is corke


def test_front_door_exports():
    assert mm_drake.WriteUrdfFromDH is WriteUrdfFromDH
    assert mm_drake.LinkMassProperties is LinkMassProperties


def test_the_docstring_example_runs(tmp_path, monkeypatch):
    doc = dh_urdf.__doc__
    code = textwrap.dedent(re.search(r"Example[^:]*::\n\n(.*?)\n\n\S", doc, re.S).group(1))
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile(code, "dh_urdf example", "exec"), namespace)  # noqa: S102
    robot = namespace["robot"]
    assert (tmp_path / "two_link_cart.urdf").is_file()
    for r in V.CheckAgainstMultibodyPlant(robot, num=20):
        assert r.max_error < TOL, r
    dh = MobileManipulatorModel(namespace["chain"], DifferentialDriveBase(), task="planar_pose")
    for q in V.RandomConfigurations(dh, 20, seed=48):
        np.testing.assert_allclose(robot.model.CalcEndEffectorPose(q).GetAsMatrix4(),
                                   dh.CalcEndEffectorPose(q).GetAsMatrix4(), rtol=0, atol=TOL)


# ---- bad input ---------------------------------------------------------------------------------
def _Write(chain=None, masses=None, **options):
    case = CASES["off_axis"]()
    options = {**case["options"], **options}
    return WriteUrdfFromDH(chain or case["chain"], case["masses"] if masses is None else masses,
                           name=options.pop("name", "bad"), **options)


def _Masses(index, entry):
    masses = list(OFF_AXIS_MASSES)
    masses[index] = entry
    return masses


def test_bad_mass_properties_refused():
    with pytest.raises(ValueError, match="triangle inequality I1 \\+ I2 >= I3"):
        LinkMassProperties(1.0, I=(0.1, 0.1, 0.3))
    with pytest.raises(ValueError, match="not positive semidefinite"):
        LinkMassProperties(1.0, I=(-0.1, 0.2, 0.2))
    with pytest.raises(ValueError, match="mass m must be >= 0"):
        LinkMassProperties(-1.0)
    with pytest.raises(ValueError, match="mass m must be a finite"):
        LinkMassProperties(float("nan"))
    with pytest.raises(ValueError, match="massless link .* has no rotational inertia"):
        LinkMassProperties(0.0, I=(0.1, 0.1, 0.1))
    with pytest.raises(ValueError, match="must be symmetric"):
        LinkMassProperties(1.0, I=[[1, 0.1, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(ValueError, match="got shape \\(4,\\)"):
        LinkMassProperties(1.0, I=(1, 1, 1, 1))
    with pytest.raises(ValueError, match="centre of mass r must be 3 finite"):
        LinkMassProperties(1.0, r=(0, 0))
    # In the table: named by link and joint.
    with pytest.raises(ValueError, match="link 4 \\(moved by joint 'j1'\\): the inertia I has "
                                         "principal moments .* triangle inequality"):
        _Write(masses=_Masses(3, {"m": 1.0, "r": (0, 0, 0), "I": (0.1, 0.1, 0.3)}))
    with pytest.raises(ValueError, match="link 5 .*unknown keys \\['mass'\\]"):
        _Write(masses=_Masses(4, {"mass": 1.0}))
    with pytest.raises(ValueError, match="link 6 .*expected a LinkMassProperties"):
        _Write(masses=_Masses(5, 3.0))


def test_wrong_number_of_link_entries_refused():
    with pytest.raises(ValueError, match="links holds 5 entries; expected 6, one per DH row "
                                         "\\(x, y, phi, j1, j2, j3\\)"):
        _Write(masses=OFF_AXIS_MASSES[:5])
    with pytest.raises(ValueError, match="sequence of 6 entries"):
        _Write(masses={"a": 1})


def test_mass_on_a_virtual_base_link_refused():
    with pytest.raises(ValueError, match="link 2 \\(joint 'y'\\) has mass 1 kg: DH links 1 and "
                                         "2 are the base's translations"):
        _Write(masses=_Masses(1, LinkMassProperties(1.0)))


def test_joint_moving_no_mass_refused():
    with pytest.raises(ValueError, match="joint 6 \\('j3'\\) moves only massless links"):
        _Write(masses=_Masses(5, None))


def _Chain(rows, **kw):
    return SerialChain(rows, X_W0=kw.pop("X_W0", RigidTransform(
        RotationMatrix.MakeYRotation(HALF_PI), [0, 0, 0])), **kw)


BASE_ROWS = [DHJoint.Prismatic(alpha=-HALF_PI, name="x"),
             DHJoint.Prismatic(alpha=HALF_PI, theta=-HALF_PI, name="y"),
             DHJoint.Revolute(d=0.3, name="phi")]
ARM_ROW = DHJoint.Revolute(a=0.2, name="j1")
SMALL_MASSES = [None, None, LinkMassProperties(5.0, I=(1, 1, 1)),
                LinkMassProperties(1.0, I=(0.1, 0.1, 0.1))]


@pytest.mark.parametrize("chain, message", [
    (lambda: _Chain([DHJoint.Revolute(name="x")] + BASE_ROWS[1:] + [ARM_ROW]),
     "DH joint 1 \\('x'\\) is revolute .* must translate along the world's X"),
    (lambda: _Chain(BASE_ROWS + [ARM_ROW], X_W0=RigidTransform()),
     "DH joint 1 \\('x'\\) is prismatic about/along \\[0.0, 0.0, 1.0\\]"),
    (lambda: _Chain([DHJoint.Prismatic(name="x")] + BASE_ROWS[1:] + [ARM_ROW]),
     "DH joint 2 \\('y'\\) is prismatic about/along \\[1.0, 0.0, 0.0\\] .* must translate "
     "along the world's Y"),
    (lambda: _Chain(BASE_ROWS[:2] + [DHJoint.Revolute(alpha=0.3, d=0.3, name="phi"),
                                     DHJoint.Revolute(a=0.2, alpha=0.2, name="j1")]),
     None),  # a twisted joint 3 is fine: its axis is z_2 (standard DH)
    (lambda: _Chain([BASE_ROWS[0], DHJoint.Prismatic(alpha=HALF_PI, theta=-HALF_PI, a=0.1,
                                                     name="y"), BASE_ROWS[2], ARM_ROW]),
     "turns about the vertical through \\(0.1, 0\\) m at q = 0, not through the point"),
    (lambda: _Chain(BASE_ROWS), "the chain has 3 joints; expected .* at least one arm joint"),
    (lambda: JointChain.FromDH(_Chain(BASE_ROWS + [ARM_ROW])), "must be a DH SerialChain"),
])
def test_chain_that_is_not_a_planar_base_refused(chain, message):
    chain = chain()
    n = chain.num_joints()
    masses = (SMALL_MASSES + [LinkMassProperties(1.0)] * n)[:n]
    if message is None:
        WriteUrdfFromDH(chain, masses, name="ok", effort=1.0, velocity=1.0)
        return
    with pytest.raises(ValueError, match=message):
        WriteUrdfFromDH(chain, masses, name="bad", effort=1.0, velocity=1.0)


@pytest.mark.parametrize("options, message", [
    (dict(effort=None), "joints \\['j1', 'j2', 'j3'\\] have no effort limit: pass effort="),
    (dict(velocity=-1.0), "velocity limit of joint 'j1' must be > 0"),
    (dict(limits={"phi": {"lower": 0.0, "upper": 1.0}}), "limits given for base joint 'phi'"),
    (dict(limits={"j4": {}}), "unknown joint 'j4'; the arm joints are \\['j1', 'j2', 'j3'\\]"),
    (dict(limits={"j1": {"lower": 1.0}}), "joint 'j1': give both lower and upper"),
    (dict(limits={"j1": {"lower": 1.0, "upper": 1.0}}), "lower limit 1 must be below"),
    (dict(limits={"j1": {"min": 1.0}}), "unknown keys \\['min'\\]"),
    (dict(limits={"j1": 3.0}), "must be a JointLimits or a dict"),
    (dict(name=""), "name must be a non-empty string"),
    (dict(geometry="mesh"), "geometry must be one of"),
    (dict(link_radius=0.0), "link_radius must be > 0"),
    (dict(link_names=["a", "b"]), "link_names must hold 4 names"),
    (dict(link_names=["a", "b", "b", "d"]), "must all differ"),
    (dict(link_names=["world", "b", "c", "d"]), "no link may be named 'world'"),
    (dict(end_effector="j1_x", link_names=["a", "b", "c", "j1_x"]), "must all differ"),
])
def test_bad_options_refused(options, message):
    with pytest.raises(ValueError, match=message):
        _Write(**options)


def test_prismatic_joint_needs_a_range():
    case = CASES["lift"]()
    with pytest.raises(ValueError, match="prismatic joint 'lift' needs a position range"):
        WriteUrdfFromDH(case["chain"], case["masses"], name="bad", effort=1.0, velocity=1.0)


def test_end_effector_joint_name_clash_refused():
    rows = BASE_ROWS + [DHJoint.Revolute(a=0.2, name="tool_joint")]
    with pytest.raises(ValueError, match="'tool_joint' would have the name of a chain joint"):
        WriteUrdfFromDH(_Chain(rows), SMALL_MASSES, name="bad", end_effector="tool",
                        effort=1.0, velocity=1.0)
