"""What :func:`~mm_drake.robots.from_urdf.FromUrdf` changes in a published URDF before Drake
reads it, and why: non-physical inertias of welded bodies, and what Drake's parser ignores.

**Inertias.** Published descriptions often give small parts an inertia no body can have (PR2's
``sensor_mount_link`` and ``double_stereo_link``: principal moments 0.001, 0.001, 0.01 kg m²,
against the triangle inequality I1 + I2 >= I3; TIAGo's antennas: a negative moment). Drake's
parser would replace each with an arbitrary ~1 kg inertia and a warning; mm_drake refuses them
(:mod:`mm_drake.dynamics.mass_properties`), every one of them in one message, or repairs them by
a policy, ``inertia_repair=``:

- ``"point_mass"`` (the default): the link keeps its mass and centre of mass, its rotational
  inertia about the centre of mass becomes zero. Always possible, and what it changes is
  bounded: the mass and centre of mass, which set the gravity load g(q) and the translational
  part of D(q), are the file's; only the link's own rotation inertia goes, a contribution to
  the rotational inertia of the body it is welded to no larger than its largest moment as
  written (reported in :class:`InertiaRepair`). The written values are wrong anyway, so no
  repair recovers "the" inertia; this one adds none.
- ``"geometry"``: what Drake's own inertia fixer (``python -m pydrake.multibody.fix_inertia``)
  does: the link's inertia as a uniform solid of its collision geometry (its visual geometry
  where it has no collision geometry) with the file's mass, computed by Drake's
  ``CalcSpatialInertia`` (STL meshes through their OBJ copy); the centre of mass moves to the
  geometry's. Plausible where the geometry is the part's body; wrong for a sensor frame drawn as
  a marker. A link without usable geometry is refused.
- ``"refuse"``: every such link is refused (one message naming all of them, with the numbers).

Only bodies welded off the chain are repaired: links whose joint to their parent is fixed in
the welded description (fixed in the file, or welded there: the head, the other arm, the
grippers, the sensors). A *chain body* — the root link (the base) and the child of every joint
that still moves (the chain's joints, a wheel-level model's wheels) — carries the inertia its
joint's dynamics are made of: a non-physical one there is refused under every policy, with the
numbers (correct the file, or name the link in ``point_mass_links`` to accept a point mass
knowingly).

**What Drake ignores.** Drake's URDF parser warns about, and then ignores, elements mm_drake
does not use either; at every plant made (a PR2 plant: 34 warnings). They are removed from the
text Drake parses and counted (:func:`mm_drake.description.edit.WithoutWhatDrakeIgnores`, which
lists them), so that a robot's summary says in one line what went
(``UrdfRobot.removed_elements``, :func:`FormatRemoved`); anything else Drake says passes
through.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, Mesh, Sphere
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.tree import CalcSpatialInertia, SpatialInertia, UnitInertia

from mm_drake.description.edit import ChainBodies, WithInertials
from mm_drake.dynamics.mass_properties import NonPhysicalInertias

if TYPE_CHECKING:
    from mm_drake.description.tree import GeometrySummary, LinkDescription, UrdfDescription

__all__ = [
    "INERTIA_REPAIRS",
    "FormatRemoved",
    "InertiaFromGeometry",
    "InertiaRepair",
    "RepairInertias",
]

#: The policies of ``inertia_repair=`` (see the module docstring); the first is the default.
INERTIA_REPAIRS = ("point_mass", "geometry", "refuse")


@dataclass(frozen=True)
class InertiaRepair:
    """One link's inertia as the file gives it and as repaired.

    ``method`` is ``"point_mass"`` or ``"geometry"``; ``mass`` [kg] is the file's (kept);
    ``file_moments`` the principal moments as written [kg m²] (ascending; what broke the rules),
    ``moments`` those after the repair; ``p_LCm`` the centre of mass in the link frame after it
    [m]; ``welded_to`` the chain body the link rides on; ``problem`` the refusal the repair
    answers."""

    link: str
    method: str
    mass: float
    file_moments: tuple[float, float, float]
    moments: tuple[float, float, float]
    p_LCm: tuple[float, float, float]
    welded_to: str
    problem: str

    def Describe(self) -> str:
        """One line: the link, what the file gave and what it became."""
        before = ", ".join(f"{m:.3g}" for m in self.file_moments)
        if self.method == "point_mass":
            after = "a point mass (rotational inertia 0)"
        else:
            after = "the inertia of its geometry (moments " + \
                ", ".join(f"{m:.3g}" for m in self.moments) + " kg m^2)"
        return (f"{self.link} ({self.mass:g} kg, on {self.welded_to}): principal moments "
                f"{before} kg m^2 -> {after}")

    def as_dict(self) -> dict:
        return {"link": self.link, "method": self.method, "mass": self.mass,
                "file_moments": list(self.file_moments), "moments": list(self.moments),
                "p_LCm": list(self.p_LCm), "welded_to": self.welded_to}


# ---- inertias ----------------------------------------------------------------------------------
def _Moments(I: np.ndarray) -> tuple[float, float, float]:
    return tuple(float(m) + 0.0 for m in np.linalg.eigvalsh(0.5 * (I + I.T)))


def _DrakeShape(geometry: GeometrySummary):
    """The Drake shape of a URDF geometry, or None where Drake cannot compute its inertia."""
    from mm_drake.robots.meshes import StlToObj

    if geometry.kind == "box":
        return Box(*geometry.size)
    if geometry.kind == "cylinder":
        return Cylinder(geometry.radius, geometry.length)
    if geometry.kind == "capsule":
        return Capsule(geometry.radius, geometry.length)
    if geometry.kind == "sphere":
        return Sphere(geometry.radius)
    if geometry.kind == "mesh" and geometry.resolved_path:
        scale = geometry.scale or (1.0, 1.0, 1.0)
        if max(scale) - min(scale) > 1e-12 * max(abs(s) for s in scale):
            return None  # A non-uniform scale: not in every Drake version's Mesh.
        path = geometry.resolved_path
        if path.lower().endswith(".stl"):
            path = str(StlToObj(path))
        elif not path.lower().endswith(".obj"):
            return None
        return Mesh(path, float(scale[0]))
    return None


def InertiaFromGeometry(link: LinkDescription) -> tuple[np.ndarray, np.ndarray] | None:
    """(p_LCm, I_Cm_L): the centre of mass [m] and the rotational inertia about it in the link
    frame [kg m²] of a uniform solid of the link's collision geometry (its visual geometry
    where it has none) with the link's mass, as Drake's ``fix_inertia`` computes it
    (``CalcSpatialInertia`` of each shape, shifted and summed); None where the link has no
    geometry Drake can use (or its volume is 0)."""
    shapes = []
    for geometries in (link.collisions, link.visuals):
        shapes = [(g, _DrakeShape(g)) for g in geometries]
        if shapes and all(shape is not None for _, shape in shapes):
            break
        shapes = []
    if not shapes:
        return None
    M_LLo_L = SpatialInertia(0.0, np.zeros(3), UnitInertia(0.0, 0.0, 0.0))
    for geometry, shape in shapes:
        try:
            M_GGo_G = CalcSpatialInertia(shape, 1.0)  # density 1 kg/m³: the mass is the volume
        except (RuntimeError, ValueError):
            return None
        X_LG = RigidTransform(RollPitchYaw(*geometry.rpy), np.array(geometry.xyz, dtype=float))
        M_LLo_L += M_GGo_G.ReExpress(X_LG.rotation()).Shift(-X_LG.translation())
    volume = M_LLo_L.get_mass()
    if not (volume > 0.0 and math.isfinite(volume)):
        return None
    p_LCm = M_LLo_L.get_com()
    M_LCm_L = M_LLo_L.Shift(p_LCm)
    I = M_LCm_L.CalcRotationalInertia().CopyToFullMatrix3() * (link.mass / volume)
    return p_LCm, I


def RepairInertias(text: str, description: UrdfDescription, policy: str,
                   where: str) -> tuple[str, tuple[InertiaRepair, ...]]:
    """(the URDF text with the non-physical inertias of its welded bodies repaired by
    ``policy``, the repairs made); see the module docstring.

    Raises:
        ValueError: for an unknown policy; naming every link refused, with its numbers: a chain
            body's (under any policy), every welded one under ``"refuse"``, and under
            ``"geometry"`` those without geometry to compute an inertia from.
    """
    if policy not in INERTIA_REPAIRS:
        raise ValueError(f"inertia_repair must be one of {list(INERTIA_REPAIRS)}; got "
                         f"{policy!r}")
    problems = NonPhysicalInertias(text, where)
    if not problems:
        return text, ()
    bodies, welded_to = ChainBodies(text)
    refused = {}
    for link, problem in problems.items():
        if link in bodies:
            refused[link] = (f"{problem}. It is a chain body (the base or a link a moving joint "
                             "turns), whose inertia the dynamics D(q) are made of: correct the "
                             "file (or, knowingly, point_mass_links=[...] keeps its mass as a "
                             "point mass)")
        elif policy == "refuse":
            refused[link] = problem
    repairs, inertials = [], {}
    for link, problem in problems.items():
        if link in refused:
            continue
        data = description.links[link]
        mass = data.mass
        file_I = data.I_Cm_L
        method = policy if mass > 0.0 else "point_mass"  # a massless link: inertia 0
        if method == "point_mass":
            p_LCm, I = data.p_LCm, np.zeros((3, 3))
        else:
            computed = InertiaFromGeometry(data)
            if computed is None:
                refused[link] = (f"{problem}; inertia_repair='geometry' finds no collision or "
                                 "visual geometry Drake can compute its inertia from")
                continue
            p_LCm, I = computed
        inertials[link] = (p_LCm, I)
        repairs.append(InertiaRepair(
            link=link, method=method, mass=mass, file_moments=_Moments(file_I),
            moments=_Moments(I), p_LCm=tuple(float(v) for v in p_LCm),
            welded_to=welded_to.get(link, link), problem=problem))
    if refused:
        hint = ""
        if policy == "refuse" and not (set(refused) & bodies):
            hint = (" (inertia_repair='point_mass' keeps the mass and centre of mass of these "
                    "welded parts and drops their rotational inertia)")
        prefix = f"{where}: "
        parts = [p[len(prefix):] if p.startswith(prefix) else p for p in refused.values()]
        count = f"{len(refused)} links refused" if len(refused) > 1 else "link refused"
        raise ValueError(f"{where}: {count} for a non-physical inertia "
                         f"({', '.join(refused)}): " + "; ".join(parts) + hint)
    return WithInertials(text, inertials), tuple(repairs)


def FormatRemoved(removed: dict[str, int]) -> str:
    """One line: what :func:`~mm_drake.description.edit.WithoutWhatDrakeIgnores` removed
    (``"nothing"`` if nothing)."""
    if not removed:
        return "nothing"
    return ", ".join(f"{count} {what}" for what, count in removed.items())
