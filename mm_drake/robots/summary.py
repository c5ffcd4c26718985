"""What a robot is, in a few lines: :meth:`Robot.Summary` (``mm-drake verify`` prints it first).

The summary says what was built from the description, so that a user sees at once whether it
is the robot meant: the sizes of q, η, λ and the task (n, m, k, p), the total mass in Drake's
plant against the sum of the URDF's link masses (the two agree unless a link is not in the plant,
which the summary then shows), the base and its wheel radius, track and reference offset, the
chain's joints, what was welded or locked off the chain, the inertias repaired, what was removed
because Drake's parser ignores it, where the base stands, and the warnings given when it was
built.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from mm_drake.robots.robot import Robot

__all__ = ["RobotSummary", "SummarizeRobot"]


@dataclass(frozen=True)
class RobotSummary:
    """What :func:`SummarizeRobot` reports (SI units: kg, m, rad).

    ``welded`` holds the joints off the chain welded at their value (name → value; None for a
    floating or planar joint welded at its origin), ``locked`` the joints the user locked;
    ``repaired`` one line per repaired inertia, ``removed`` what was removed from the text
    Drake parses (kind → count), ``support`` one line on the base's ground contacts (None where
    the description gives none); ``total_mass`` is None for a robot without a plant (a car-like
    base); ``warnings`` the description warnings given at build time."""

    name: str
    urdf: str
    n: int
    m: int
    k: int
    p: int
    task: str
    base: str
    positions: tuple[str, ...]
    actuators: tuple[str, ...]
    chain_joints: tuple[str, ...]
    end_effector: str
    total_mass: float | None
    urdf_mass: float
    wheel_radius: float | None = None
    track: float | None = None
    reference_offset: float | None = None
    wheel_joints: tuple[str, ...] = ()
    welded: dict = field(default_factory=dict)
    locked: dict = field(default_factory=dict)
    point_mass_links: tuple[str, ...] = ()
    repaired: tuple[str, ...] = ()
    removed: dict = field(default_factory=dict)
    support: str | None = None
    warnings: tuple[str, ...] = ()

    def as_dict(self) -> dict:
        """JSON-ready."""
        out = {name: getattr(self, name) for name in self.__dataclass_fields__}
        for name, value in out.items():
            if isinstance(value, tuple):
                out[name] = list(value)
        return out

    def _MassLine(self) -> str:
        if self.total_mass is None:
            return (f"  mass: no plant (no dynamics for this base); the URDF's links sum to "
                    f"{self.urdf_mass:.6g} kg")
        line = (f"  mass {self.total_mass:.6g} kg in the plant; the URDF's links sum to "
                f"{self.urdf_mass:.6g} kg")
        if abs(self.total_mass - self.urdf_mass) > 1e-9 * max(1.0, self.urdf_mass):
            line += f" (they differ by {self.total_mass - self.urdf_mass:+.6g} kg)"
        return line

    def Format(self) -> str:
        """The summary as a few lines of text."""
        def Names(names, limit=12):
            names = list(names)
            shown = ", ".join(names[:limit])
            return shown + (f", … ({len(names)} in all)" if len(names) > limit else "") \
                if names else "none"

        lines = [
            f"robot {self.name} ({self.urdf})",
            f"  n = {self.n} coordinates, m = {self.m} actuators, k = {self.k} constraints, "
            f"p = {self.p} task coordinates ({self.task})",
            self._MassLine(),
            f"  base: {self.base}",
        ]
        if self.wheel_radius is not None:
            lines.append(f"  wheels {Names(self.wheel_joints)}: radius {self.wheel_radius:.6g} m, "
                         f"track {self.track:.6g} m, reference offset "
                         f"{self.reference_offset:.6g} m")
        elif self.wheel_joints:
            lines.append(f"  wheels: {Names(self.wheel_joints)}")
        lines.append(f"  chain: {Names(self.chain_joints)}; end effector {self.end_effector}")
        if self.locked:
            lines.append("  locked: " + ", ".join(f"{k} = {v:g}" for k, v in self.locked.items()))
        welded = {k: v for k, v in self.welded.items() if k not in self.locked}
        if welded:
            moved = [k for k, v in welded.items() if v not in (0.0, None)]
            lines.append(f"  welded off the chain: {len(welded)} joints ({Names(welded)})"
                         + (f"; not at 0: {Names(moved)}" if moved else ""))
        if self.point_mass_links:
            lines.append(f"  point masses (given): {Names(self.point_mass_links)}")
        for repaired in self.repaired:
            lines.append(f"  repaired inertia: {repaired}")
        if self.removed:
            from mm_drake.robots.repairs import FormatRemoved

            lines.append(f"  removed (Drake's parser ignores them): {FormatRemoved(self.removed)}")
        if self.support is not None:
            lines.append(f"  support: {self.support}")
        for warning in self.warnings:
            lines.append(f"  warning: {warning}")
        return "\n".join(lines)


def SummarizeRobot(robot: Robot) -> RobotSummary:
    """The summary of any robot (a preset, a ``FromUrdf`` robot, a robot file's); builds its
    multibody plant (once: :meth:`Robot.MakeMultibodyDynamics`) for the total mass."""
    from pydrake.multibody.tree import BodyIndex

    model = robot.model
    positions = model.position_names()
    base = model.base
    total = None
    if getattr(robot, "has_dynamics", True):
        plant = robot.MakeMultibodyDynamics().plant
        world = plant.world_body().index()
        total = sum(plant.get_body(BodyIndex(i)).default_mass()
                    for i in range(plant.num_bodies()) if BodyIndex(i) != world)
    description = robot.Description()
    wheels = getattr(robot, "wheels", None)
    chain_joints = tuple(n for n in positions[base.num_chain_positions():model.chain.num_joints()])
    extra = {}
    if wheels is not None:
        extra.update(wheel_radius=wheels.radius, track=wheels.track,
                     reference_offset=wheels.reference_offset)
    support = None
    if hasattr(robot, "Support"):
        polygon = robot.Support()
        support = polygon.Describe() if polygon is not None else (
            "not found: no sphere or horizontal cylinder among the collision geometry rigid "
            "with the base (wheels, casters) to take the ground contacts from")
    return RobotSummary(
        name=robot.name, urdf=str(robot.urdf_path), n=model.num_positions(),
        m=model.num_actuators(), k=model.num_constraints(), p=model.num_task_coordinates(),
        task=model.task.name, base=base.description(), positions=tuple(positions),
        actuators=tuple(model.actuator_velocity_names()), chain_joints=chain_joints,
        end_effector=robot.end_effector, total_mass=None if total is None else float(total),
        urdf_mass=float(description.total_mass()),
        wheel_joints=tuple(getattr(robot, "wheel_joints", ()) or ()),
        welded=dict(getattr(robot, "welded_joints", {}) or {}),
        locked=dict(getattr(robot, "locked_joints", {}) or {}),
        point_mass_links=tuple(getattr(robot, "point_mass_links", ()) or ()),
        repaired=tuple(r.Describe() for r in getattr(robot, "repaired_inertias", ())),
        removed=dict(getattr(robot, "removed_elements", {}) or {}),
        support=support, warnings=tuple(getattr(robot, "description_warnings", ())),
        **extra)
