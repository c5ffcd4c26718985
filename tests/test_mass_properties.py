"""Non-physical mass properties are refused (mm_drake.dynamics.mass_properties): Drake's URDF
parser alone would log a warning and simulate an arbitrary ~1 kg inertia in their place."""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint, SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from test_urdf_and_multibody import _CapturedDrakeLog

import mm_drake.dynamics.multibody_plant as multibody_plant
from mm_drake.dynamics.mass_properties import (
    INERTIA_RELATIVE_TOLERANCE,
    ValidatePlantMassProperties,
    ValidateUrdfMassProperties,
)
from mm_drake.dynamics.multibody import MultibodyDynamics
from mm_drake.dynamics.multibody_plant import (
    AddMobileManipulatorToBuilder,
    LoadMobileManipulatorPlant,
)
from mm_drake.robots.pioneer_cyton import PIONEER_CYTON_5DOF_URDF

# link4's <inertial> in the robot's URDF, the one the bad variants replace.
LINK4_MASS = '<mass value="1.2"/>'
LINK4_INERTIA = '<inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0025" iyz="0" izz="0.0025"/>'
LINK4_ORIGIN = '<origin xyz="0.075 0 0" rpy="0 0 0"/>\n      <mass value="1.2"/>'


@pytest.fixture(scope="module")
def urdf_text():
    return PIONEER_CYTON_5DOF_URDF.read_text()


def _Write(tmp_path, text, old, new, name="bad.urdf"):
    assert text.count(old) == 1, old
    path = tmp_path / name
    path.write_text(text.replace(old, new))
    return path


def _AssertRefused(path, match):
    """Refused by both loaders and by the file check alone, and Drake never warned (the check
    runs before Drake's parser)."""
    with _CapturedDrakeLog() as records:
        with pytest.raises(ValueError, match=match) as error:
            LoadMobileManipulatorPlant(path)
        with pytest.raises(ValueError, match=match):
            AddMobileManipulatorToBuilder(DiagramBuilder(), path)
        with pytest.raises(ValueError, match=match):
            ValidateUrdfMassProperties(path)
    assert [r.getMessage() for r in records] == []
    assert str(path) in str(error.value)
    return str(error.value)


@pytest.mark.parametrize("old, new, match", [
    (LINK4_MASS, '<mass value="-1.2"/>',
     r"link 'link4': <mass value='-1.2'> is negative; expected a mass >= 0 kg"),
    (LINK4_MASS, '<mass value="nan"/>',
     r"link 'link4': <mass value> = 'nan'; expected a finite number"),
    (LINK4_MASS, '<mass value="inf"/>',
     r"link 'link4': <mass value> = 'inf'; expected a finite number"),
    (LINK4_MASS, '<mass value="heavy"/>',
     r"link 'link4': <mass value> = 'heavy' is not a number"),
    (LINK4_MASS, '<mass/>', r"link 'link4': <inertial> has no <mass value=...>"),
    (LINK4_MASS, '', r"link 'link4': <inertial> has no <mass value=...>"),
    (LINK4_INERTIA, LINK4_INERTIA.replace('ixy="0"', 'ixy="0.1.2"'),
     r"link 'link4': <inertia ixy> = '0.1.2' is not a number"),
    (LINK4_INERTIA, LINK4_INERTIA.replace('izz="0.0025"', 'izz="NaN"'),
     r"link 'link4': <inertia izz> = 'NaN'; expected a finite number"),
    (LINK4_INERTIA, LINK4_INERTIA.replace(' iyz="0"', ''),
     r"link 'link4': <inertial> has no <inertia> iyz; expected all six"),
    (LINK4_INERTIA, '', r"link 'link4': <inertial> has no <inertia> ixx ixy ixz iyy iyz izz"),
    (LINK4_ORIGIN, LINK4_ORIGIN.replace('xyz="0.075 0 0"', 'xyz="0.075 0"'),
     r"link 'link4': <inertial><origin xyz='0.075 0'>; expected three finite numbers"),
    (LINK4_ORIGIN, LINK4_ORIGIN.replace('rpy="0 0 0"', 'rpy="0 x 0"'),
     r"link 'link4': <inertial><origin rpy> = 'x' is not a number"),
    # Not PSD: ixy = 0.002 gives the x-y block the eigenvalues 0.0015 -+ sqrt(0.001^2 + 0.002^2).
    (LINK4_INERTIA, LINK4_INERTIA.replace('ixy="0"', 'ixy="0.002"'),
     r"link 'link4': the inertia \(ixx=0.0005, ixy=0.002, .*\) is not positive semidefinite: "
     r"its principal moments are -0.000736067977, 0.0025, 0.00373606798 kg m\^2; expected all "
     r">= 0"),
    (LINK4_INERTIA, LINK4_INERTIA.replace('ixx="0.0005"', 'ixx="-0.0005"'),
     r"link 'link4': the inertia .* is not positive semidefinite"),
    # Triangle inequality: 0.0005 + 0.0025 < 0.0040.
    (LINK4_INERTIA, LINK4_INERTIA.replace('izz="0.0025"', 'izz="0.004"'),
     r"link 'link4': the inertia .* has principal moments 0.0005, 0.0025, 0.004 kg m\^2, which "
     r"violate the triangle inequality I1 \+ I2 >= I3 by 0.001 kg m\^2"),
    # A massless link with an inertia (Drake would make it ~1 kg).
    (LINK4_MASS, '<mass value="0"/>',
     r"link 'link4' has mass 0 but a non-zero inertia \(ixx=0.0005, .*\); expected a positive "
     r"mass, or a zero inertia"),
])
def test_non_physical_link4_refused(tmp_path, urdf_text, old, new, match):
    _AssertRefused(_Write(tmp_path, urdf_text, old, new), match)


def test_joint_that_moves_only_massless_links_refused(tmp_path, urdf_text):
    # link5 massless (and without inertia): joint5 then moves nothing but link5 and the
    # massless end-effector link.
    start = urdf_text.index('<link name="link5">')
    inertial = urdf_text[urdf_text.index("<inertial>", start):
                         urdf_text.index("</inertial>", start) + len("</inertial>")]
    path = _Write(tmp_path, urdf_text, inertial, "")
    _AssertRefused(path, r"joint 'joint5' \(continuous\) moves only massless links "
                         r"\(end_effector, link5\); expected a joint to move some mass")
    # The same for a mass of exactly 0 with a zero inertia.
    zero = ('<inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" '
            'izz="0"/></inertial>')
    _AssertRefused(_Write(tmp_path, urdf_text, inertial, zero, "zero.urdf"),
                   r"joint 'joint5' \(continuous\) moves only massless links")


def test_massless_virtual_links_allowed(urdf_text):
    # The robot's base_x, base_y and end_effector links are massless by design: they load, and
    # the masses the check returns are the file's.
    masses = ValidateUrdfMassProperties(PIONEER_CYTON_5DOF_URDF)
    assert masses == {"base_x": 0.0, "base_y": 0.0, "base_link": 9.0, "link4": 1.2,
                      "link5": 0.8, "end_effector": 0.0}


def test_flat_plate_on_the_triangle_inequality(tmp_path, urdf_text):
    # I3 = I1 + I2 exactly (a flat plate; 0.25 + 0.5 = 0.75 in binary) is physical: accepted,
    # and Drake agrees (no warning). One part in 1e13 above it is beyond Drake's own tolerance
    # (16 eps of half the trace, ~3e-16 relative): refused here, replaced by Drake otherwise.
    assert INERTIA_RELATIVE_TOLERANCE == 16 * np.finfo(float).eps
    plate = '<inertia ixx="0.25" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.75"/>'
    path = _Write(tmp_path, urdf_text, LINK4_INERTIA, plate, "plate.urdf")
    with _CapturedDrakeLog() as records:
        plant = LoadMobileManipulatorPlant(path)
    assert [r.getMessage() for r in records] == []
    assert plant.GetBodyByName("link4").default_mass() == 1.2
    over = plate.replace('izz="0.75"', 'izz="0.7500000000001"')
    _AssertRefused(_Write(tmp_path, urdf_text, LINK4_INERTIA, over, "over.urdf"),
                   r"violate the triangle inequality I1 \+ I2 >= I3 by 1e-13 kg m\^2")


def test_drake_substitution_caught_after_parsing(tmp_path, urdf_text, monkeypatch):
    # The check after parsing, on its own: with the file check switched off, Drake's parser
    # replaces the negative mass (and warns), and the loader still refuses.
    path = _Write(tmp_path, urdf_text, LINK4_MASS, '<mass value="-1.2"/>')
    monkeypatch.setattr(multibody_plant, "ValidateUrdfMassProperties", lambda p: {"link4": -1.2})
    with _CapturedDrakeLog() as records:
        with pytest.raises(ValueError, match=r"link 'link4' has mass -1.2 kg in the file but 1 kg "
                                             r"in Drake's plant: Drake's parser replaced"):
            LoadMobileManipulatorPlant(path)
    assert any("mass > 0" in r.getMessage() for r in records)


def test_plant_checks(tmp_path):
    # Plants made without a URDF: a NaN spatial inertia, and a joint moving a massless body.
    plant = MultibodyPlant(0.0)
    body = plant.AddRigidBody("nan_body", SpatialInertia.NaN())
    plant.AddJoint(RevoluteJoint("j", plant.world_frame(), body.body_frame(), [0, 0, 1]))
    plant.Finalize()
    with pytest.raises(ValueError, match=r"Body 'nan_body' has a spatial inertia that is not "
                                         r"physically valid \(mass nan kg"):
        ValidatePlantMassProperties(plant)
    with pytest.raises(ValueError, match="'nan_body'"):
        MultibodyDynamics(plant)

    plant = MultibodyPlant(0.0)
    inner = plant.AddRigidBody("massless", SpatialInertia.Zero())
    outer = plant.AddRigidBody("massive", SpatialInertia.SolidSphereWithMass(2.0, 0.05))
    plant.AddJoint(RevoluteJoint("j1", plant.world_frame(), inner.body_frame(), [0, 0, 1]))
    plant.AddJoint(RevoluteJoint("j2", inner.body_frame(), outer.body_frame(), [0, 0, 1]))
    plant.Finalize()
    # j1 moves the massless body and the massive one that hangs from it: fine.
    ValidatePlantMassProperties(plant)
    MultibodyDynamics(plant)

    plant = MultibodyPlant(0.0)
    massless = plant.AddRigidBody("massless", SpatialInertia.Zero())
    plant.AddJoint(RevoluteJoint("spin", plant.world_frame(), massless.body_frame(), [0, 0, 1]))
    plant.Finalize()
    with pytest.raises(ValueError, match=r"Joint 'spin' moves only massless bodies \(massless\)"):
        MultibodyDynamics(plant)


def test_not_a_urdf_left_to_drake(tmp_path):
    # Malformed XML and non-URDF files pass the file check untouched (Drake reports them).
    broken = tmp_path / "broken.urdf"
    broken.write_text('<robot name="broken"><link name="a"></robot>')
    assert ValidateUrdfMassProperties(broken) == {}
    sdf = tmp_path / "model.sdf"
    sdf.write_text('<?xml version="1.0"?><sdf version="1.7"><model name="m"/></sdf>')
    assert ValidateUrdfMassProperties(sdf) == {}


def test_every_non_physical_inertia_is_named_at_once(tmp_path, urdf_text):
    """Two bad links: one error, on one line, naming both with their numbers; the same links
    from NonPhysicalInertias (which the repairs of FromUrdf start from)."""
    from mm_drake.dynamics.mass_properties import NonPhysicalInertias

    flat = LINK4_INERTIA.replace('ixx="0.0005"', 'ixx="0.01"')  # I3 = 0.01 > 0.0025 + 0.0025
    text = urdf_text.replace(LINK4_INERTIA, flat)
    link5 = 'iyy="0.0020482666666666667" iyz="0"'  # link5's inertia in the URDF
    assert text.count(link5) == 1
    text = text.replace(link5, 'iyy="-0.0020482666666666667" iyz="0"')
    path = tmp_path / "two_bad.urdf"
    path.write_text(text)
    with pytest.raises(ValueError) as error:
        ValidateUrdfMassProperties(path)
    message = str(error.value)
    assert message.startswith(f"{path}: 2 links have an inertia no body can have (link4, link5): ")
    assert "link 'link4': the inertia (ixx=0.01, " in message and "triangle inequality" in message
    assert "link 'link5': the inertia (" in message and "not positive semidefinite" in message
    assert "\n" not in message and message.count(str(path)) == 1
    assert list(NonPhysicalInertias(text, path)) == ["link4", "link5"]
