"""A robot: its kinematic model and its dynamics, from one description.

A :class:`Robot` is what the plant, the controller, the closed loop, ``verify`` and the command
line take. It holds

- the kinematic model (:class:`~mm_drake.kinematics.model.MobileManipulatorModel`: the chain,
  the wheeled base and its constraints, the task posture);
- the robot's description for Drake (a URDF and the packages its meshes come from), from which
  the MultibodyPlant — D(q), C(q, q̇) q̇, g(q), the geometry for visualization — is built, with
  the map from the model's q to the plant's positions and the plant frame that is the end
  effector E.

The two are checked to describe the same robot when the dynamics are made (the end effector's
pose from both at random configurations, see
:class:`~mm_drake.dynamics.reduced.ReducedDynamics`), so a model can never silently run with
another robot's inertias.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from mm_drake.codegen import Cached
from mm_drake.dynamics.limits import ActuatorLimits
from mm_drake.dynamics.multibody import MultibodyDynamics
from mm_drake.dynamics.multibody_plant import (
    CheckTimeStep,
    ParseUrdf,
    PositionNames,
    ValidateMobileManipulatorPlant,
)
from mm_drake.dynamics.reduced import INPUT_MATRIX_S, ReducedDynamics
from mm_drake.kinematics.model import MobileManipulatorModel

if TYPE_CHECKING:
    from pydrake.geometry import SceneGraph
    from pydrake.multibody.plant import MultibodyPlant_
    from pydrake.multibody.tree import ModelInstanceIndex

    from mm_drake.description.tree import UrdfDescription
    from mm_drake.dynamics.reduced import InputMatrixSpec
    from mm_drake.robots.summary import RobotSummary

__all__ = ["Robot"]


@dataclass(frozen=True)
class CheckReference:
    """What a robot offers its verification beyond its description (``Robot.CheckReference``;
    the paper's robot fills it, another robot leaves it empty and the checks choose for it).

    Attributes:
        start: (q0, η0) of the closed-loop checks (None: the best-conditioned of random
            configurations inside the joint limits).
        linearization_q: q at which the closed loop is linearized (None: ``start``'s, or the
            checks' choice).
        planar_circle: for the planar-pose task, the circle (centre, radius [m], period [s]) the
            closed-loop checks track from ``start`` (None: a small move from the start).
        paper_closed_form: whether p_WE(q) is the paper's closed form (Table 1's robot).
        other_convention: the same robot described by the other DH convention (a function
            making it), whose kinematics must equal this one's; None: it has one description.
    """

    start: tuple | None = None
    linearization_q: tuple | None = None
    planar_circle: tuple | None = None
    paper_closed_form: bool = False
    other_convention: Callable[[], Robot] | None = None


class Robot:
    """A wheeled mobile manipulator: kinematic model + dynamics from one description.

    Args:
        model: the kinematic model (its q, η, task posture).
        urdf_path: the robot's URDF (the description of its links, inertias and geometry).
        end_effector: the URDF frame (link) that is the model's end-effector frame E.
        plant_positions: for each coordinate of the model's q, the name of the plant
            coordinate it is (see :attr:`MultibodyDynamics.joint_names`; a single-DOF joint's
            name); default: the plant's own order.
        name: for printing (default: the model's name).
        package_paths: package name -> folder, for ``package://`` URIs of the URDF.
        input_matrix: the input matrix E(q) of eq. 7 that :meth:`MakeDynamics` uses by default
            (``"S"``, the paper's choice, or what ``ReducedDynamics`` takes: a constant n × m
            array, e.g. a wheel-level model's selection of the actuated joints).

    Raises:
        ValueError: a bad argument, a URDF that does not load, a plant coordinate that is
            unknown, or a model and description that do not agree (checked when the dynamics
            are first made: :meth:`MakeDynamics`).

    A subclass may describe the robot to Drake differently by overriding :meth:`AddToPlant`
    (everything that builds a plant calls it), as long as the plant has the coordinates that
    ``plant_positions`` names: :class:`~mm_drake.robots.from_urdf.UrdfRobot` parses a welded
    copy of the URDF and adds a ``PlanarJoint`` for the base.
    """

    def __init__(self, model: MobileManipulatorModel, urdf_path: str | os.PathLike[str], *,
                 end_effector: str, plant_positions: Sequence[str] | None = None,
                 name: str | None = None, package_paths: dict | None = None,
                 input_matrix: InputMatrixSpec | None = INPUT_MATRIX_S) -> None:
        if not isinstance(model, MobileManipulatorModel):
            raise ValueError(f"model must be a MobileManipulatorModel; got {type(model).__name__}")
        path = Path(urdf_path).expanduser().resolve()
        if not path.is_file():
            raise FileNotFoundError(f"the robot's URDF was not found: {path}")
        if not isinstance(end_effector, str) or not end_effector:
            raise ValueError(f"end_effector must be a frame name; got {end_effector!r}")
        self._model = model
        self._urdf_path = path
        self._end_effector = end_effector
        self._plant_positions = None if plant_positions is None else tuple(plant_positions)
        self._name = name or model.name
        self._package_paths = dict(package_paths or {})
        self._input_matrix = INPUT_MATRIX_S if input_matrix is None else input_matrix

    # ---- description ---------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self._name

    @property
    def model(self) -> MobileManipulatorModel:
        """The kinematic model (A, S, J, B, Ḃη, the task posture)."""
        return self._model

    @property
    def urdf_path(self) -> Path:
        return self._urdf_path

    @property
    def end_effector(self) -> str:
        """The plant frame that is the end-effector frame E."""
        return self._end_effector

    @property
    def package_paths(self) -> dict:
        return dict(self._package_paths)

    @property
    def plant_coordinates(self) -> tuple[str, ...] | None:
        """For each coordinate of the model's q, the name of the plant coordinate it is (a
        single-DOF joint's name, or ``<planar joint>_x`` / ``_y`` / ``_theta``); None: the
        plant's own order."""
        return self._plant_positions

    def __repr__(self):
        return f"Robot({self._name!r}, {self._model!r}, urdf={self._urdf_path.name!r})"

    def CheckReference(self) -> CheckReference:
        """What this robot offers its verification beyond its description (none here: a
        robot with a closed form, a second description or a documented start overrides
        this)."""
        return CheckReference()

    # ---- the description in Drake ---------------------------------------------------------
    def AddToPlant(self, plant: MultibodyPlant) -> ModelInstanceIndex:
        """Adds the robot's model (from its URDF) to a plant that is not finalized; returns the
        model instance."""
        parser = Parser(plant)
        for package, folder in self._package_paths.items():
            parser.package_map().Add(package, str(folder))
        return ParseUrdf(plant, self._urdf_path, strict_parsing=False, parser=parser)

    def MakeMultibodyPlant(self, time_step: float = 0.0) -> MultibodyPlant:
        """A new finalized MultibodyPlant (float) of the robot, without a SceneGraph."""
        plant = MultibodyPlant(time_step=CheckTimeStep(time_step))
        self.AddToPlant(plant)
        plant.Finalize()
        ValidateMobileManipulatorPlant(plant, None)
        return plant

    def AddToBuilder(self, builder: DiagramBuilder,
                     time_step: float = 0.0) -> tuple[MultibodyPlant, SceneGraph]:
        """Adds a MultibodyPlant with the robot (and its geometry) and a SceneGraph to
        ``builder``; returns (plant, scene_graph), the plant finalized."""
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, CheckTimeStep(time_step))
        self.AddToPlant(plant)
        plant.Finalize()
        return plant, scene_graph

    def PlantPositionOrder(self, plant: MultibodyPlant_) -> list[int]:
        """For each coordinate of the model's q, its index among the plant's positions."""
        names = PositionNames(plant)
        if self._plant_positions is None:
            if len(names) != self._model.num_positions():
                raise ValueError(
                    f"the URDF {self._urdf_path.name} has {len(names)} coordinates {names} but "
                    f"the model {self._model.num_positions()} {list(self._model.position_names())}"
                )
            return list(range(len(names)))
        order = []
        for wanted in self._plant_positions:
            if wanted not in names:
                raise ValueError(
                    f"the URDF {self._urdf_path.name} has no coordinate {wanted!r}; its "
                    f"coordinates are {names}")
            order.append(names.index(wanted))
        return order

    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), each of shape (n,): the limits of the model's q from the robot's
        description (its MultibodyPlant's joint position limits, read from the URDF's
        ``<limit>``; ±inf where there is none), within the model's own
        (``MobileManipulatorModel.position_limits``, e.g. a steering stop). New arrays."""
        def Build():
            model_lower, model_upper = self._model.position_limits()
            try:
                plant = self.MakeMultibodyPlant()
            except ValueError:  # A robot without dynamics (a car-like base): the model's own.
                return model_lower, model_upper
            order = self.PlantPositionOrder(plant)
            lower = plant.GetPositionLowerLimits()[order]
            upper = plant.GetPositionUpperLimits()[order]
            return np.maximum(lower, model_lower), np.minimum(upper, model_upper)

        lower, upper = Cached(self, "position_limits", Build)
        return lower.copy(), upper.copy()

    def MakeMultibodyDynamics(self, mass_scale: float = 1.0) -> MultibodyDynamics:
        """D, C q̇, g of the robot (its MultibodyPlant, built once and shared; each evaluation
        context gets a workspace of its own), every mass and inertia times ``mass_scale``."""
        nominal = Cached(self, "multibody_dynamics", self._BuildMultibodyDynamics)
        return nominal if mass_scale == 1.0 else nominal.ScaleMassesAndInertias(mass_scale)

    def _BuildMultibodyDynamics(self) -> MultibodyDynamics:
        plant = self.MakeMultibodyPlant()
        return MultibodyDynamics(plant, end_effector=self._end_effector,
                                 position_order=self.PlantPositionOrder(plant))

    @property
    def input_matrix(self) -> InputMatrixSpec:
        """The input matrix E(q) that :meth:`MakeDynamics` uses by default (``"S"`` unless the
        robot says otherwise)."""
        return self._input_matrix

    def MakeDynamics(self, *, input_matrix: InputMatrixSpec | None = None,
                     mass_scale: float = 1.0) -> ReducedDynamics:
        """The reduced dynamics of eqs. 7-9 (input matrix E, default :attr:`input_matrix`;
        masses and inertias times ``mass_scale``). The first call checks that the model and
        the description describe the same robot."""
        key = None
        if input_matrix is None:
            input_matrix = self._input_matrix
            key = ("dynamics", "default")  # the robot's own E, built once
        if isinstance(input_matrix, str):
            key = ("dynamics", input_matrix)
        if key is not None:
            nominal = Cached(self, key, lambda: ReducedDynamics(
                self._model, self.MakeMultibodyDynamics(), input_matrix))
        else:
            nominal = ReducedDynamics(self._model, self.MakeMultibodyDynamics(), input_matrix)
        return nominal if mass_scale == 1.0 else nominal.WithMassScale(mass_scale)

    def Summary(self) -> RobotSummary:
        """What was built (n, m, k, p, the total mass against the URDF's, the base and its
        wheels, the chain, what was welded, locked or repaired): a
        :class:`~mm_drake.robots.summary.RobotSummary` (``.Format()``, ``.as_dict()``);
        ``mm-drake verify`` prints it first."""
        from mm_drake.robots.summary import SummarizeRobot

        return SummarizeRobot(self)

    def FreeBaseDescription(self) -> tuple[str, str]:
        """(URDF text, root link): the robot's description with its base free instead of on
        the model's planar coordinates (x, y, φ), for a plant in which the base moves on its
        own (the contact twin, ``mm_drake.contact``). Robots that can give one override this."""
        raise ValueError(f"robot {self._name!r} ({type(self).__name__}) gives no free-base "
                         "description; the contact twin needs a wheel-level preset "
                         "(PioneerCyton5Dof(wheel_level=True), Tiago(wheel_level=True)) or "
                         "FromUrdf(..., wheel_level=True)")

    # ---- actuator limits -------------------------------------------------------------------
    @property
    def gravity_compensated_joints(self) -> tuple[str, ...]:
        """The joints whose gravity torque a passive mechanism carries (a counterbalance, e.g.
        PR2's spring-balanced arms), by their names in the description: the effort limit of
        such a joint bounds its motor's share, τ_j minus the joint's holding torque against
        gravity (``mm_drake.robots.limits``). Empty unless declared
        (:meth:`DeclareGravityCompensation`, a robot file's ``gravity_compensated_joints``)."""
        return self.__dict__.get("_gravity_compensated_joints", ())

    def DeclareGravityCompensation(self, joints: Sequence[str]) -> None:
        """Declares :attr:`gravity_compensated_joints` (replacing any declared before): each
        a joint of q that one actuator drives, by its description's or the model's name.
        Raises ValueError naming a joint that is not one."""
        from mm_drake.robots.limits import CheckGravityCompensatedJoints

        self._gravity_compensated_joints = CheckGravityCompensatedJoints(self, joints)

    def Description(self) -> UrdfDescription:
        """The robot's description as read (a ``UrdfDescription``): its links, joints and
        their ``<limit>`` elements."""
        from mm_drake.description.read import ReadUrdfDescription

        return Cached(self, "urdf_description", lambda: ReadUrdfDescription(
            self._urdf_path, package_paths=self._package_paths or None))

    def ActuatorLimits(self) -> ActuatorLimits:
        """The effort and velocity limits of each actuator (each entry of τ and η) from the
        description: an actuator whose η_j is the rate of one joint (a wheel-level base's
        wheels, the arm's joints; the row of S(q) that is the unit row e_j) has that joint's
        ``<limit effort velocity>``; any other (a base-level drive's v) none (inf)."""
        return Cached(self, "actuator_limits", self._ReadActuatorLimits)

    def _ReadActuatorLimits(self) -> ActuatorLimits:
        from mm_drake.robots.limits import ActuatorCoordinates

        model = self._model
        coordinates = self._plant_positions or model.position_names()
        joints = self.Description().joints
        effort, velocity = [], []
        for i in ActuatorCoordinates(model):
            joint = joints.get(coordinates[i]) if i is not None else None
            limits = joint.limits if joint is not None else None
            effort.append(limits.effort if limits is not None and limits.effort else np.inf)
            velocity.append(limits.velocity if limits is not None and limits.velocity
                            else np.inf)
        return ActuatorLimits(model.actuator_velocity_names(), effort, velocity)
