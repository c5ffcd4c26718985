"""Refusing robot descriptions whose mass properties are not physical.

Drake's URDF parser does not refuse a negative mass, a NaN, or an inertia that no body can have:
it logs a warning and puts an arbitrary inertia of about 1 kg in its place, and the simulation
runs on that. mm_drake checks the file before Drake reads it, and the plant after, and raises
``ValueError`` instead.

The rules (the URDF's ``<inertial>`` gives the mass m, the centre of mass and the rotational
inertia I about it):

1. Every number of ``<inertial>`` is a finite number (``<origin>``'s xyz/rpy, ``<mass value>``,
   the six ``<inertia>`` entries), and ``<mass>`` and ``<inertia>`` with all six entries are
   there (the URDF specification requires them).
2. m >= 0. A massless link (m = 0, or no ``<inertial>``) is allowed: virtual links such as the
   Pioneer's ``base_x``/``base_y`` and the end-effector frame are massless on purpose. A massless
   link must have I = 0.
3. For m > 0, I is symmetric (URDF gives its six distinct entries) and physically possible: its
   principal moments (eigenvalues) I1 <= I2 <= I3 are >= 0 (positive semidefinite) and satisfy
   the triangle inequality I1 + I2 >= I3, which holds for every body (I3 = I1 + I2 is a flat
   plate). Tolerance: Drake's own, 16 machine epsilons of half the trace (the largest moment any
   body with these moments can have), so that what passes here Drake never replaces.
4. Every joint that moves (not ``fixed``) carries mass: the links it moves (its child and all
   that hang from it) weigh more than 0. A joint that moves only massless links gives D(q) a zero
   row and column. (A joint whose moved mass all lies on its axis with no inertia about it is not
   caught here; D(q)'s positive definiteness is checked by the tests of the robot.)

Rules 1-3 are checked in the file (:func:`ValidateUrdfMassProperties`, or
:func:`ValidateUrdfStringMassProperties` for URDF text; every link whose inertia breaks rule 2
or 3 is named in one error, and :func:`NonPhysicalInertias` lists them for a repair), so Drake's
warning-and-substitute never hides them; after parsing, :func:`ValidateParsedMasses` checks that
Drake kept every link's mass, and :func:`ValidatePlantMassProperties` checks rules 2-4 on any
finalized plant (Drake's ``SpatialInertia.IsPhysicallyValid``, and the mass each joint moves).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pydrake.multibody.tree import BodyIndex, JointIndex

from mm_drake.description.elements import ElementFromFile, ElementFromText, XmlError

if TYPE_CHECKING:
    from pydrake.multibody.plant import MultibodyPlant, MultibodyPlant_
    from pydrake.multibody.tree import ModelInstanceIndex

__all__ = [
    "INERTIA_RELATIVE_TOLERANCE",
    "NonPhysicalInertias",
    "ValidateParsedMasses",
    "ValidatePlantMassProperties",
    "ValidateUrdfMassProperties",
    "ValidateUrdfStringMassProperties",
]

#: Drake's tolerance of RotationalInertia::CouldBePhysicallyValid, relative to half the trace.
INERTIA_RELATIVE_TOLERANCE = 16 * np.finfo(float).eps

_INERTIA_ENTRIES = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")

# The URDF name of Drake's world body; its <inertial>, if any, is never used.
_WORLD = "world"


def _Number(path, link, what, text) -> float:
    """``text`` as a finite float, or a ValueError naming the file, link and attribute."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ValueError(
            f"{path}: link {link!r}: {what} = {text!r} is not a number; expected a finite number"
        ) from None
    if not math.isfinite(value):
        raise ValueError(f"{path}: link {link!r}: {what} = {text!r}; expected a finite number")
    return value


def _RotationalInertiaProblem(path, link, mass: float, I: np.ndarray) -> str | None:
    """What breaks rules 2 and 3 in one link's rotational inertia I about its centre of mass (the
    message, naming the file, the link and the numbers), or None."""
    entries = ", ".join(f"{n}={I[i, j]:g}" for n, (i, j) in zip(
        _INERTIA_ENTRIES, ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))))
    if mass == 0.0:
        if np.any(I != 0.0):
            return (f"{path}: link {link!r} has mass 0 but a non-zero inertia ({entries}); "
                    "expected a positive mass, or a zero inertia for a massless link (Drake "
                    "would put about 1 kg in its place)")
        return None
    moments = np.linalg.eigvalsh(I)  # Ascending: I1 <= I2 <= I3.
    tolerance = INERTIA_RELATIVE_TOLERANCE * 0.5 * abs(np.trace(I))
    principal = ", ".join(f"{m:.9g}" for m in moments)
    if moments[0] < -tolerance:
        return (f"{path}: link {link!r}: the inertia ({entries}) is not positive semidefinite: "
                f"its principal moments are {principal} kg m^2; expected all >= 0")
    excess = moments[2] - (moments[0] + moments[1])
    if excess > tolerance:
        return (f"{path}: link {link!r}: the inertia ({entries}) has principal moments "
                f"{principal} kg m^2, which violate the triangle inequality I1 + I2 >= I3 by "
                f"{excess:.3g} kg m^2 (no body has such an inertia; I3 = I1 + I2 is a flat "
                "plate: round its values so that the inequality holds)")
    return None


def _LinkMass(path, link_element, problems: dict[str, str] | None = None) -> float:
    """Rules 1-3 for one <link>; returns its mass (0 without <inertial>). With ``problems``, a
    rotational inertia that breaks rule 2 or 3 is recorded there (link -> message) instead of
    raised, so that every such link of a file is reported at once."""
    link = link_element.get("name")
    inertial = link_element.find("inertial")
    if inertial is None:
        return 0.0
    origin = inertial.find("origin")
    if origin is not None:
        for attribute in ("xyz", "rpy"):
            text = origin.get(attribute)
            if text is None:
                continue
            parts = text.split()
            if len(parts) != 3:
                raise ValueError(
                    f"{path}: link {link!r}: <inertial><origin {attribute}={text!r}>; expected "
                    "three finite numbers"
                )
            for part in parts:
                _Number(path, link, f"<inertial><origin {attribute}>", part)
    mass_element = inertial.find("mass")
    if mass_element is None or mass_element.get("value") is None:
        raise ValueError(
            f"{path}: link {link!r}: <inertial> has no <mass value=...>; expected the link's "
            "mass in kg (a URDF <inertial> requires it)"
        )
    text = mass_element.get("value")
    mass = _Number(path, link, "<mass value>", text)
    if mass < 0.0:
        raise ValueError(
            f"{path}: link {link!r}: <mass value={text!r}> is negative; expected a mass >= 0 kg "
            "(0 only for a massless link)"
        )
    inertia = inertial.find("inertia")
    missing = [n for n in _INERTIA_ENTRIES if inertia is None or inertia.get(n) is None]
    if missing:
        raise ValueError(
            f"{path}: link {link!r}: <inertial> has no <inertia> {' '.join(missing)}; expected "
            "all six of ixx ixy ixz iyy iyz izz (a URDF <inertial> requires them)"
        )
    v = {n: _Number(path, link, f"<inertia {n}>", inertia.get(n)) for n in _INERTIA_ENTRIES}
    I = np.array([[v["ixx"], v["ixy"], v["ixz"]],
                  [v["ixy"], v["iyy"], v["iyz"]],
                  [v["ixz"], v["iyz"], v["izz"]]])
    problem = _RotationalInertiaProblem(path, link, mass, I)
    if problem is not None:
        if problems is None:
            raise ValueError(problem)
        problems[link] = problem
    return mass


def _IsJoint(element) -> bool:
    # URDF <joint> and Drake's extension <drake:joint> (a namespaced tag).
    return element.tag == "joint" or element.tag.endswith("}joint")


def ValidateUrdfMassProperties(urdf_path: str | os.PathLike[str]) -> dict[str, float]:
    """Checks the rules of this module's docstring in a URDF file, before any parser reads it.

    A file that is not well-formed XML, or not a URDF (root element other than ``<robot>``), is
    left to Drake's parser to report. Returns each link's mass in kg, by link name.

    Raises:
        ValueError: naming the file, the link (or joint), the value found and what is expected.
    """
    path = Path(urdf_path)
    try:
        root = ElementFromFile(path)
    except XmlError:
        return {}
    return _ValidateRobotElement(root, path)


def ValidateUrdfStringMassProperties(text: str,
                                     where: str | os.PathLike[str]) -> dict[str, float]:
    """The checks of :func:`ValidateUrdfMassProperties` on URDF text (e.g. a welded copy of a
    file, for ``Parser.AddModelsFromString``); ``where`` names it in the messages (the file it
    was made from)."""
    try:
        root = ElementFromText(text)
    except XmlError:
        return {}
    return _ValidateRobotElement(root, where)


def _ValidateRobotElement(root, path) -> dict[str, float]:
    if root.tag != "robot":
        return {}
    masses, problems = {}, {}
    for link_element in root.findall("link"):
        name = link_element.get("name")
        if name == _WORLD:
            continue
        masses[name] = _LinkMass(path, link_element, problems)
    if problems:
        raise ValueError(_AllInertiaProblems(path, problems))
    children = {}  # parent link -> [(joint name, joint type, child link)]
    for joint in filter(_IsJoint, root):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            continue  # Drake reports the malformed joint.
        children.setdefault(parent.get("link"), []).append(
            (joint.get("name"), joint.get("type"), child.get("link")))
    for moving in children.values():
        for joint_name, joint_type, child in moving:
            if joint_type == "fixed":
                continue
            moved = _Subtree(child, children)
            if sum(masses.get(link, 0.0) for link in moved) == 0.0:
                raise ValueError(
                    f"{path}: joint {joint_name!r} ({joint_type}) moves only massless links "
                    f"({', '.join(sorted(moved))}); expected a joint to move some mass (else "
                    "D(q) has a zero row): give one of those links a positive <mass>"
                )
    return masses


def _AllInertiaProblems(path, problems: dict[str, str]) -> str:
    """One message for every link whose inertia no body can have (one line: the command line
    prints an error as one line)."""
    if len(problems) == 1:
        return next(iter(problems.values()))
    prefix = f"{path}: "
    parts = [p[len(prefix):] if p.startswith(prefix) else p for p in problems.values()]
    return (f"{path}: {len(problems)} links have an inertia no body can have "
            f"({', '.join(problems)}): " + "; ".join(parts))


def NonPhysicalInertias(text: str, where: str | os.PathLike[str]) -> dict[str, str]:
    """Every link of URDF text whose rotational inertia breaks rule 2 (a massless link with an
    inertia) or rule 3 (not positive semidefinite, or the triangle inequality), link name ->
    the message :func:`ValidateUrdfStringMassProperties` would raise for it alone; {} for text
    that is not a URDF. The other rules (numbers, masses) still raise here: they have no
    repair."""
    try:
        root = ElementFromText(text)
    except XmlError:
        return {}
    if root.tag != "robot":
        return {}
    problems = {}
    for link_element in root.findall("link"):
        if link_element.get("name") != _WORLD:
            _LinkMass(where, link_element, problems)
    return problems


def _Subtree(link, children) -> list[str]:
    """``link`` and every link that hangs from it."""
    out, stack, seen = [], [link], set()
    while stack:
        current = stack.pop()
        if current in seen:
            continue  # A loop in a malformed file; Drake reports it.
        seen.add(current)
        out.append(current)
        stack.extend(child for _, _, child in children.get(current, ()))
    return out


def ValidateParsedMasses(plant: MultibodyPlant, model_instance: ModelInstanceIndex,
                         masses: dict[str, float], urdf_path: str | os.PathLike[str]) -> None:
    """Checks that Drake's parser kept the mass the file gives each link (``masses`` from
    :func:`ValidateUrdfMassProperties`): the parser puts an arbitrary ~1 kg inertia in place of
    one it cannot use, and only logs a warning.

    Raises:
        ValueError: naming the file, the link, the file's mass and the plant's.
    """
    for body_index in plant.GetBodyIndices(model_instance):
        body = plant.get_body(body_index)
        expected = masses.get(body.name())
        if expected is None:
            continue
        got = body.default_mass()
        if not (abs(got - expected) <= 1e-12 * max(abs(expected), 1.0)):
            raise ValueError(
                f"{urdf_path}: link {body.name()!r} has mass {expected:g} kg in the file but "
                f"{got:g} kg in Drake's plant: Drake's parser replaced its inertia (see its "
                "warning); expected a physically valid <inertial>"
            )


def ValidatePlantMassProperties(plant: MultibodyPlant_) -> None:
    """Checks rules 2-4 of this module's docstring on a finalized MultibodyPlant of any scalar
    type (its bodies' default spatial inertias, which are float).

    Raises:
        ValueError: naming the body (or joint), the value and what is expected.
    """
    world = plant.world_body().index()
    for i in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        if body.index() == world:
            continue
        M_BBo_B = body.default_spatial_inertia()
        mass = M_BBo_B.get_mass()
        if not (math.isfinite(mass) and mass >= 0.0) or not M_BBo_B.IsPhysicallyValid():
            raise ValueError(
                f"Body {body.name()!r} has a spatial inertia that is not physically valid (mass "
                f"{mass:g} kg, centre of mass {M_BBo_B.get_com()}, rotational inertia about its "
                f"origin\n{M_BBo_B.CalcRotationalInertia().CopyToFullMatrix3()});\nexpected a "
                "finite mass >= 0 and an inertia that satisfies the triangle inequality"
            )
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        if joint.num_velocities() == 0:
            continue
        moved = [plant.get_body(b) for b in plant.GetBodiesKinematicallyAffectedBy([joint.index()])]
        if sum(b.default_mass() for b in moved) == 0.0:
            raise ValueError(
                f"Joint {joint.name()!r} moves only massless bodies "
                f"({', '.join(b.name() for b in moved)}); expected a joint to move some mass "
                "(else D(q) has a zero row): give one of those bodies a positive mass"
            )
