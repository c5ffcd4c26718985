"""The contact-physics twin: the same robot as a Drake ``MultibodyPlant`` with a free base on a
floor, its wheels rolling by friction, driven through its wheel motors by the same
``TaskSpaceController`` as the ideal model.

The ideal model (``MobileManipulatorPlant`` of a wheel-level robot) never slips: the rolling
constraints hold by construction. Drake's ``MultibodyPlant`` has no velocity-level constraint
(its coupler, distance, ball and weld constraints are position-level), so the nonholonomic model
cannot be built from it; instead the twin lets the floor do the work, as a real floor does.

What the twin is (frames: W world, B the root link of the base, Wh a wheel):

- the robot's description with its base free (``Robot.FreeBaseDescription()``: no floor
  coordinates; Drake gives the root link a floating joint), the wheel joints and arm joints as
  in the wheel-level model (one description, not a second hand-written model);
- a discrete plant (``time_step``, default 1 ms) solved by SAP (``approximation`` "sap",
  Drake's convex solver; "lagged" uses it too, with Hunt-Crossley dissipation), point contact;
- contact with the floor only: each driven wheel is a sphere of the wheel radius at its centre
  (a cylinder on a half-space puts point contact on either rim, run to run), every collision
  sphere rigid with the base (the casters) is kept, all other collision geometry is dropped (the
  robot touches nothing but the floor here). The floor is a large box whose top is z = 0;
- Coulomb friction μ between wheels and floor (both given μ, so Drake's combination
  2 μ₁μ₂/(μ₁+μ₂) is μ), frictionless casters (``caster_mu`` 0: a swivel caster resists no
  motion along the floor);
- contact stiffness from a static sinkage (default 0.1 mm: k = m g / (N δ) for N contacts of
  equal stiffness, casters ``caster_stiffness_ratio`` times softer or stiffer), critically
  damped (relaxation time 2√(m/(N k)) for SAP, the matching Hunt-Crossley dissipation for
  "lagged"). SAP's ``sap_near_rigid_threshold`` is 0 by default: at its Drake default (1) SAP
  softens near-rigid contact in proportion to the time step, which sinks the wheels and shrinks
  their rolling radius (2.8 mm at 10 ms);
- with a ``scene`` (:class:`~mm_drake.scene.scene.Scene`), its obstacles too, as stiff as the
  floor (friction μ_floor), and the robot's collision geometry
  (:class:`~mm_drake.scene.collision.RobotCollisionGeometry`, default its convex-hull
  substitutes) on every link but the wheels and casters (the root link keeps its shapes),
  with the wheels' stiffness and μ: those shapes touch only the obstacles (filtered against the
  floor and the robot's own shapes), so a robot that runs into an obstacle feels it.
  :meth:`ContactTwin.ObstacleContactForce` and the monitor's ``obstacle_force`` port give the
  total force of the obstacles on the robot. Without a scene the twin is as before;
- output ports computed from the current state (``use_sampled_output_ports`` off), so the state
  written into a context before a run is what the controller and the loggers see at t = 0;
- one joint actuator per entry of τ (wheel motors, arm joints), in τ's order, with the
  description's effort limits (Drake clamps the actuation to them in a discrete plant), so a
  controller that asks for more gets what a motor gives.

:class:`FreeBaseToModelState` maps the twin's state to the model's [q; η]: (x, y, φ) from B's
pose (φ = its yaw, in (−π, π]; the control law wraps angle errors), the wheel and arm joints'
angles and rates. η holds only the wheel and arm rates, as the ideal model's: the base's own
velocity, which the ideal model derives from the wheels, is the floor's business here.

Known artefacts, measured with a prototype and checked by the tests and benchmarks: in a
discrete plant the lateral slip of a turning wheel includes about v·ω·dt (the velocity is made
slip-free along the heading at the start of each step); the contact's compliance (0.1 mm) shrinks
the rolling radius by that much.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from pydrake.geometry import (
    AddContactMaterial,
    Box,
    CollisionFilterDeclaration,
    GeometrySet,
    ProximityProperties,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlantConfig,
)
from pydrake.systems.framework import BasicVector, LeafSystem

from mm_drake.description.edit import ContactText, JointChildLinks
from mm_drake.kinematics.wheel_base import DifferentialDriveWheelBase
from mm_drake.robots.meshes import MeshcatVisualUrdf
from mm_drake.robots.robot import Robot
from mm_drake.scene.collision import RobotCollisionGeometry
from mm_drake.scene.scene import Scene
from mm_drake.validation import NonNegative, Positive

if TYPE_CHECKING:
    import numpy.typing as npt
    from pydrake.geometry import SceneGraph
    from pydrake.multibody.plant import ContactResults, MultibodyPlant
    from pydrake.systems.framework import Context, DiagramBuilder

__all__ = [
    "APPROXIMATIONS",
    "ContactParameters",
    "ContactTwin",
    "FreeBaseToModelState",
    "WheelContactMonitor",
]

#: Drake's discrete contact approximations the twin accepts (all solved by SAP's convex solver).
APPROXIMATIONS = ("sap", "lagged", "similar")
#: Standard gravity [m/s²] (Drake's default gravity field).
GRAVITY = 9.81
#: The floor box: its top face is z = 0.
_FLOOR_SIZE = (400.0, 400.0, 1.0)
#: The floor's own friction coefficient; each geometry gets the μ that combines with it to the
#: one asked for (Drake combines μ₁, μ₂ as 2 μ₁μ₂/(μ₁+μ₂)).
_FLOOR_MU = 1.0
#: The floor's point stiffness over the wheels'.
_FLOOR_STIFFNESS_RATIO = 1e4
#: The largest μ the twin takes (the combination above reaches at most 2 μ_floor).
MAX_MU = 1.9


def _AgainstFloor(mu):
    """The geometry's μ that gives ``mu`` against the floor: 2 x·1/(x+1) = μ, x = μ/(2 − μ)."""
    return mu / (2.0 * _FLOOR_MU - mu) * _FLOOR_MU if mu > 0.0 else 0.0


@dataclass(frozen=True)
class ContactParameters:
    """How the twin's floor contact is modelled (see the module docstring).

    Attributes:
        mu: Coulomb friction between the driven wheels and the floor (>= 0).
        caster_mu: friction of the casters (>= 0; 0: free swivel casters).
        time_step: the discrete plant's step [s].
        approximation: Drake's discrete contact approximation (:data:`APPROXIMATIONS`).
        near_rigid_threshold: SAP's ``sap_near_rigid_threshold`` (0: no softening).
        sinkage: the static sinkage [m] the point stiffness is chosen for.
        caster_stiffness_ratio: the casters' stiffness over the wheels'.
        effort_limits: give the twin's motors the description's effort limits.
        joint_damping: keep the joints' viscous damping of the description (URDF
            ``<dynamics damping>``). Off by default: the ideal model (eq. 7) has none, and the
            comparison is meant to show what contact alone changes.
    """

    mu: float = 1.0
    caster_mu: float = 0.0
    time_step: float = 1e-3
    approximation: str = "sap"
    near_rigid_threshold: float = 0.0
    sinkage: float = 1e-4
    caster_stiffness_ratio: float = 1.0
    effort_limits: bool = True
    joint_damping: bool = False

    def __post_init__(self):
        for name in ("mu", "caster_mu"):
            value = NonNegative(name, getattr(self, name), owner="ContactParameters")
            if value > MAX_MU:
                raise ValueError(f"ContactParameters: {name} must be at most {MAX_MU} (a "
                                 f"friction coefficient); got {value!r}")
        Positive("time_step", self.time_step, "s", owner="ContactParameters")
        NonNegative("near_rigid_threshold", self.near_rigid_threshold,
                    owner="ContactParameters")
        Positive("sinkage", self.sinkage, "m", owner="ContactParameters")
        Positive("caster_stiffness_ratio", self.caster_stiffness_ratio,
                 owner="ContactParameters")
        if self.approximation not in APPROXIMATIONS:
            raise ValueError(f"ContactParameters: approximation must be one of "
                             f"{list(APPROXIMATIONS)}; got {self.approximation!r}")

    def AsDict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class _Sphere:
    link: str
    xyz: tuple
    radius: float
    is_wheel: bool


class ContactTwin:
    """The contact twin of a wheel-level robot: how to build its plant and read its state.

    Args:
        robot: a wheel-level robot (its base a ``DifferentialDriveWheelBase``) that gives a
            free-base description (``PioneerCyton5Dof(wheel_level=True)``,
            ``Tiago(wheel_level=True)``, ``FromUrdf(..., wheel_level=True)``).
        parameters: a :class:`ContactParameters` (default μ = 1, 1 ms, SAP).

        scene: obstacles the robot can run into (see the module docstring); None: the floor
            only.
        collision: the robot's collision geometry against the scene (default
            ``RobotCollisionGeometry(robot)``); only with a scene.

    Raises ValueError for a robot that is not wheel level or gives no free-base description.
    """

    def __init__(self, robot: Robot, parameters: ContactParameters | None = None,
                 scene: Scene | None = None,
                 collision: RobotCollisionGeometry | None = None) -> None:
        if not isinstance(robot, Robot):
            raise ValueError(f"robot must be an mm_drake Robot; got {type(robot).__name__}")
        base = robot.model.base
        if not isinstance(base, DifferentialDriveWheelBase):
            raise ValueError(
                f"the contact twin drives a robot through its wheel motors: it needs the "
                f"wheel-level model (e.g. PioneerCyton5Dof(wheel_level=True)); {robot.name!r} "
                f"has the base {base.description()}")
        self.robot = robot
        self.parameters = parameters or ContactParameters()
        if not isinstance(self.parameters, ContactParameters):
            raise ValueError(f"parameters must be ContactParameters; got {parameters!r}")
        text, self.root_link = robot.FreeBaseDescription()
        model = robot.model
        coordinates = robot.plant_coordinates or model.position_names()
        self.wheel_joints = tuple(coordinates[-2:])
        wheel_links = []
        joints = JointChildLinks(text)
        for name in self.wheel_joints:
            if name not in joints:
                raise ValueError(f"the free-base description of {robot.name!r} has no wheel "
                                 f"joint {name!r}")
            wheel_links.append(joints[name])
        self.wheel_links = tuple(wheel_links)
        self.text, spheres = ContactText(text, self.root_link, self.wheel_links,
                                         base.wheel_radius)
        self.spheres = [_Sphere(*sphere) for sphere in spheres]
        # The joint of each coordinate of q after (x, y, φ), and of each actuator.
        self.coordinate_joints = tuple(coordinates[3:])
        n, m = model.num_positions(), model.num_actuators()
        S = np.asarray(model.CalcS(np.full(n, 0.3)), dtype=float)
        self.actuated_joints = []
        for j in range(m):
            unit = np.zeros(m)
            unit[j] = 1.0
            rows = [i for i in range(3, n) if np.array_equal(S[i], unit)]
            self.actuated_joints.append(coordinates[rows[0]])
        self.actuated_joints = tuple(self.actuated_joints)
        self.limits = robot.ActuatorLimits()
        self.plant = None
        if scene is not None and not isinstance(scene, Scene):
            raise ValueError(f"scene must be an mm_drake.scene.Scene or None; got "
                             f"{type(scene).__name__}")
        if collision is not None and scene is None:
            raise ValueError("collision is the robot's geometry against a scene; give a scene")
        if collision is not None and (not isinstance(collision, RobotCollisionGeometry)
                                      or collision.robot is not robot):
            raise ValueError("collision must be a RobotCollisionGeometry of this robot")
        self.scene = scene
        self.collision = collision if collision is not None or scene is None \
            else RobotCollisionGeometry(robot)
        self.obstacle_geometry_ids: dict = {}

    # ---- the plant ------------------------------------------------------------------------
    def AddToBuilder(self, builder: DiagramBuilder) -> tuple[MultibodyPlant, SceneGraph]:
        """Adds the twin's plant and a SceneGraph to ``builder``; returns (plant,
        scene_graph), the plant finalized. A twin builds one plant (it then reads that plant's
        state): make another ContactTwin for another diagram."""
        if getattr(self, "plant", None) is not None:
            raise ValueError("this ContactTwin has built its plant already; make a new "
                             "ContactTwin(robot, parameters) for another diagram")
        p = self.parameters
        config = MultibodyPlantConfig(
            time_step=p.time_step, discrete_contact_approximation=p.approximation,
            contact_model="point", sap_near_rigid_threshold=p.near_rigid_threshold,
            use_sampled_output_ports=False)
        plant, scene_graph = AddMultibodyPlant(config, builder)
        text = MeshcatVisualUrdf(self.text)
        (instance,) = Parser(plant).AddModelsFromString(text, "urdf")
        self.instance = instance
        mass = sum(plant.get_body(i).default_mass() for i in plant.GetBodyIndices(instance))
        self.mass = mass
        wheels = [s for s in self.spheres if s.is_wheel]
        casters = [s for s in self.spheres if not s.is_wheel]
        count = len(wheels) + p.caster_stiffness_ratio * len(casters)
        k = mass * GRAVITY / (count * p.sinkage)
        share = mass / max(len(self.spheres), 1)
        relaxation = 2.0 * math.sqrt(share / k)
        hunt_crossley = 2.0 * math.sqrt(k * share) / (k * p.sinkage)
        self.stiffness = k

        def Properties(stiffness, mu):
            props = ProximityProperties()
            AddContactMaterial(dissipation=hunt_crossley, point_stiffness=stiffness,
                               friction=CoulombFriction(mu, mu), properties=props)
            props.AddProperty("material", "relaxation_time", relaxation)
            return props

        X_WFloor = RigidTransform([0.0, 0.0, -0.5 * _FLOOR_SIZE[2]])
        # Drake puts two stiffnesses in series: a floor 10⁴ times stiffer leaves each
        # geometry's own (and the dissipation, weighted by the other's stiffness, its own).
        floor_id = plant.RegisterCollisionGeometry(
            plant.world_body(), X_WFloor, Box(*_FLOOR_SIZE), "floor",
            Properties(_FLOOR_STIFFNESS_RATIO * k, _FLOOR_MU))
        plant.RegisterVisualGeometry(plant.world_body(), X_WFloor, Box(*_FLOOR_SIZE), "floor",
                                     np.array([0.85, 0.85, 0.8, 1.0]))
        sphere_ids = []
        for sphere in self.spheres:
            body = plant.GetBodyByName(sphere.link, instance)
            mu = _AgainstFloor(p.mu if sphere.is_wheel else p.caster_mu)
            stiffness = k if sphere.is_wheel else k * p.caster_stiffness_ratio
            sphere_ids.append(plant.RegisterCollisionGeometry(
                body, RigidTransform(sphere.xyz), Sphere(sphere.radius),
                f"{sphere.link}_contact", Properties(stiffness, mu)))
        robot_ids = {}
        if self.scene is not None:
            scene_ids = self.scene.AddToPlant(
                plant, contact=Properties(_FLOOR_STIFFNESS_RATIO * k, _FLOOR_MU))
            self.obstacle_geometry_ids = dict(scene_ids.collision)
            present = {plant.get_body(i).name() for i in plant.GetBodyIndices(instance)}
            # Not the wheels and casters, which touch the floor through their spheres (the
            # root link keeps its shapes, whatever spheres it carries).
            touching = {s.link for s in self.spheres} - {self.root_link}
            links = [link for link in self.collision.links
                     if link in present and link not in touching]
            robot_ids = self.collision.AddToPlant(plant, instance, links=links,
                                                  properties=Properties(k, _AgainstFloor(p.mu)))
        for name, effort in zip(self.actuated_joints, self.limits.effort):
            joint = plant.GetJointByName(name, instance)
            limit = effort if (p.effort_limits and math.isfinite(effort)) else math.inf
            plant.AddJointActuator(f"{name}_motor", joint, limit)
        if not p.joint_damping:
            for index in plant.GetJointIndices(instance):
                joint = plant.get_joint(index)
                if joint.num_velocities():
                    joint.set_default_damping_vector(np.zeros(joint.num_velocities()))
        plant.Finalize()
        if robot_ids:
            # The robot's shapes touch only the obstacles: not the floor, not each other nor
            # the contact spheres.
            shapes = GeometrySet(list(robot_ids))
            scene_graph.collision_filter_manager().Apply(
                CollisionFilterDeclaration()
                .ExcludeBetween(shapes, GeometrySet([floor_id]))
                .ExcludeWithin(GeometrySet(list(robot_ids) + sphere_ids)))
        self.robot_geometry_ids = dict(robot_ids)
        self.plant = plant
        body = plant.GetBodyByName(self.root_link, instance)
        if not body.is_floating_base_body():
            raise ValueError(f"the root link {self.root_link!r} of {self.robot.name!r} is not "
                             "a free body in the twin's plant")
        self.root_body = body
        self.wheel_bodies = tuple(plant.GetBodyByName(w, instance) for w in self.wheel_links)
        self._q_index = [plant.GetJointByName(j, instance).position_start()
                         for j in self.coordinate_joints]
        self._v_index = [plant.GetJointByName(j, instance).velocity_start()
                         for j in self.actuated_joints]
        return plant, scene_graph

    def SetModelState(self, plant_context: Context, q: npt.ArrayLike,
                      eta: npt.ArrayLike) -> None:
        """Writes the model's (q, η) into the twin's context: the base at (x, y, φ) on the floor
        (sunk by the static sinkage), moving as the wheels roll (q̇ = S η), the joints at q."""
        model = self.robot.model
        q = np.asarray(q, dtype=float)
        eta = np.asarray(eta, dtype=float)
        plant = self.plant
        X_WB = RigidTransform(RotationMatrix.MakeZRotation(q[2]),
                              [q[0], q[1], -self.parameters.sinkage])
        plant.SetFreeBodyPose(plant_context, self.root_body, X_WB)
        qdot = model.CalcQdot(q, eta)
        from pydrake.multibody.math import SpatialVelocity

        plant.SetFreeBodySpatialVelocity(plant_context, self.root_body, SpatialVelocity(
            [0.0, 0.0, qdot[2]], [qdot[0], qdot[1], 0.0]))
        positions = plant.GetPositions(plant_context)
        velocities = plant.GetVelocities(plant_context)
        for value, index in zip(q[3:], self._q_index):
            positions[index] = value
        for value, index in zip(eta, self._v_index):
            velocities[index] = value
        plant.SetPositions(plant_context, positions)
        plant.SetVelocities(plant_context, velocities)
        # SetPositions/SetVelocities keep the free body's entries just written.

    def MakeStateMap(self) -> FreeBaseToModelState:
        """The system that maps the twin's state to the model's [q; η]."""
        return FreeBaseToModelState(self)

    def MakeContactMonitor(self) -> WheelContactMonitor:
        """The system that reports each wheel's slip and contact force (see
        :class:`WheelContactMonitor`)."""
        return WheelContactMonitor(self)

    def ObstacleContactForce(self, contact_results: ContactResults) -> np.ndarray:
        """The total force [N] (3,) in W that the scene's obstacles exert on the robot, from
        the plant's ``ContactResults`` (zero without a scene or contact)."""
        obstacles = {int(i.get_value()) for i in self.obstacle_geometry_ids.values()}
        total = np.zeros(3)
        for k in range(contact_results.num_point_pair_contacts()):
            info = contact_results.point_pair_contact_info(k)
            pair = info.point_pair()
            # contact_force() is the force on body B, applied at the contact point.
            if pair.id_A.get_value() in obstacles:
                total += info.contact_force()
            elif pair.id_B.get_value() in obstacles:
                total -= info.contact_force()
        return total


def _Yaw(R):
    return math.atan2(R[1, 0], R[0, 0])


class FreeBaseToModelState(LeafSystem):
    """The twin's plant state → the model's state [q; η] (see the module docstring).

    .. pydrake_system::

        name: FreeBaseToModelState
        input_ports:
        - plant_state
        output_ports:
        - model_state
    """

    def __init__(self, twin: ContactTwin) -> None:
        super().__init__()
        plant = twin.plant
        model = twin.robot.model
        self._n, self._m = model.num_positions(), model.num_actuators()
        self._nq = plant.num_positions()
        self._pose = twin.root_body.floating_positions_start()
        self._q_index = list(twin._q_index)
        self._v_index = [self._nq + i for i in twin._v_index]
        self.DeclareVectorInputPort("plant_state", plant.num_positions() + plant.num_velocities())
        self.DeclareVectorOutputPort("model_state", self._n + self._m, self._Calc)

    def _Calc(self, context, output):
        x = self.get_input_port(0).Eval(context)
        i = self._pose
        w, a, b, c = x[i:i + 4]
        # Yaw of the quaternion (w, a, b, c): atan2(R10, R00).
        yaw = math.atan2(2.0 * (w * c + a * b), 1.0 - 2.0 * (b * b + c * c))
        values = [x[i + 4], x[i + 5], yaw]
        values += [x[k] for k in self._q_index]
        values += [x[k] for k in self._v_index]
        output.SetFromVector(values)


#: Per wheel, the monitor's outputs (in the base's frame: x forward, y left).
MONITOR_FIELDS = ("slip_lateral", "slip_longitudinal", "force_lateral", "force_traction",
                  "force_normal")


class WheelContactMonitor(LeafSystem):
    """Each driven wheel's slip and contact force, from the twin's plant.

    .. pydrake_system::

        name: WheelContactMonitor
        input_ports:
        - body_poses
        - body_spatial_velocities
        - contact_results
        output_ports:
        - wheels
        - obstacle_force (with a scene)

    Output ``wheels``: for the left then the right wheel (:data:`MONITOR_FIELDS`), in the
    base's heading frame (x_B forward along the floor, y_B to the left):

    - ``slip_lateral``, ``slip_longitudinal`` [m/s]: the velocity of the wheel's material point
      at the bottom of the wheel (its centre minus r along the world's z) along y_B and x_B
      (0 for a wheel that rolls without slipping);
    - ``force_lateral`` [N]: the floor's force on the wheel along −y_B (positive toward the
      base's right, as the ideal model's λ_lat); ``force_traction`` [N]: along x_B (as the ideal
      model's traction λ_i); ``force_normal`` [N]: along the world's z.

    Then the casters' total normal force [N] (one entry).

    With a scene, output ``obstacle_force``: the total force [N] (3,) in W of the obstacles on
    the robot (:meth:`ContactTwin.ObstacleContactForce`); contacts with obstacles are not in
    ``wheels``.
    """

    def __init__(self, twin: ContactTwin) -> None:
        super().__init__()
        plant = twin.plant
        self._plant = plant
        self._wheel_index = [b.index() for b in twin.wheel_bodies]
        self._base_index = twin.root_body.index()
        self._radius = twin.robot.model.base.wheel_radius
        centres = {s.link: np.array(s.xyz) for s in twin.spheres if s.is_wheel}
        self._centres = [centres[name] for name in twin.wheel_links]
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate())
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", plant.get_body_spatial_velocities_output_port().Allocate())
        self._contacts = self.DeclareAbstractInputPort(
            "contact_results", plant.get_contact_results_output_port().Allocate())
        self.DeclareVectorOutputPort("wheels", BasicVector(2 * len(MONITOR_FIELDS) + 1),
                                     self._Calc)
        self._twin = twin
        self._obstacles = {int(i.get_value()) for i in twin.obstacle_geometry_ids.values()}
        if twin.scene is not None:
            self.DeclareVectorOutputPort("obstacle_force", BasicVector(3),
                                         self._CalcObstacleForce)

    def _CalcObstacleForce(self, context, output):
        output.SetFromVector(self._twin.ObstacleContactForce(self._contacts.Eval(context)))

    def _Calc(self, context, output):
        poses = self._poses.Eval(context)
        velocities = self._velocities.Eval(context)
        contacts = self._contacts.Eval(context)
        R_WB = poses[int(self._base_index)].rotation().matrix()
        yaw = _Yaw(R_WB)
        ex = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        ey = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
        forces = {int(i): np.zeros(3) for i in self._wheel_index}
        caster_normal = 0.0
        for k in range(contacts.num_point_pair_contacts()):
            info = contacts.point_pair_contact_info(k)
            if self._obstacles and (info.point_pair().id_A.get_value() in self._obstacles or
                                    info.point_pair().id_B.get_value() in self._obstacles):
                continue  # an obstacle's: the obstacle_force port
            a, b = int(info.bodyA_index()), int(info.bodyB_index())
            # contact_force() is the force on body B, applied at the contact point.
            if b in forces:
                forces[b] += info.contact_force()
            elif a in forces:
                forces[a] -= info.contact_force()
            else:
                force = info.contact_force() if a == 0 else -info.contact_force()
                caster_normal += abs(force[2])
        values = []
        for index, centre in zip(self._wheel_index, self._centres):
            X_WW = poses[int(index)]
            V_WW = velocities[int(index)]
            p_WC = X_WW.multiply(centre)
            p_WP = p_WC - np.array([0.0, 0.0, self._radius])
            v_WP = V_WW.Shift(p_WP - X_WW.translation()).translational()
            f = forces[int(index)]
            values += [float(v_WP @ ey), float(v_WP @ ex), float(-(f @ ey)), float(f @ ex),
                       float(f[2])]
        values.append(caster_normal)
        output.SetFromVector(values)


