"""The bridge to Drake's MultibodyPlant: a robot's description (URDF) in a plant, and D, C q̇, g of
eq. 7 from Drake.

A mobile manipulator's description is a *stationary* serial chain: the base's planar pose is
given by joints (prismatic x, prismatic y, revolute heading, or one Drake ``PlanarJoint``), then
the arm's joints. Every joint is a weld, a single-DOF prismatic or revolute joint, or a planar
joint, so Drake's generalized positions and velocities are the paper's q and q̇ (q̇ = v), up to
the order: :class:`MultibodyDynamics` maps the model's q to the plant's positions.

Signs. The paper's dynamics (eq. 7) read

    D(q) qdd + C(q, qdot) qdot + g(q) = A(q) lambda + E(q) tau,

Drake's read ``M(q) vdot + C(q, v) v = tau_g(q) + tau_applied``. Hence D = M,
``CalcBiasTerm`` is C(q, qdot) qdot, and ``CalcGravityGeneralizedForces`` is tau_g = -g(q): this
module returns the paper's g = -tau_g. The constraint A(q)^T qdot = 0 is not in the plant (Drake
has no nonholonomic constraint); the reduction qdot = S(q) eta (eq. 8) is written elsewhere.

Where D and b = D v̇ + C q̇ + g come from. The checked convenience methods (``CalcMassMatrix``,
``CalcInverseDynamics``, ...) and the AutoDiffXd and symbolic dynamics call Drake. The float hot
paths (:meth:`MultibodyDynamics.MassMatrixAndInverseDynamics` and
:meth:`MultibodyDynamics.InverseDynamics`, through which eqs. 8 and 9 and the QP's step data
get them) take them by default from the rigid-body tree read from this same plant
(:mod:`mm_drake.dynamics.rigid_body`, checked against Drake when it is read), whose recursive
algorithms the generated code then holds inline; ``rigid_body_terms="drake"`` (or the
environment variable ``MM_DRAKE_RIGID_BODY_TERMS=drake``) makes them call Drake instead.

Frames (monogram notation): W world, B the base (``base_link``), E the end effector
(``end_effector``). ``X_WE`` is E's pose in W, ``Jq_V_WE_W`` E's spatial-velocity Jacobian with
respect to qdot, expressed in W. Units are SI.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.multibody.plant import (
    MultibodyPlant_,
)
from pydrake.multibody.tree import (
    BodyIndex,
    FrameIndex,
    JacobianWrtVariable,
    JointIndex,
    MultibodyForces_,
)
from pydrake.symbolic import Expression, ExpressionKind, Variable

from mm_drake.codegen import Param
from mm_drake.dynamics.multibody_plant import PositionNames, ValidateMobileManipulatorPlant
from mm_drake.kinematics.scalar import TRACE

if TYPE_CHECKING:
    import numpy.typing as npt
    from pydrake.math import RigidTransform_

    from mm_drake.dynamics.rigid_body import RigidBodyTree
    from mm_drake.kinematics.scalar import DrakeScalar, Scalar

__all__ = [
    "RIGID_BODY_TERMS",
    "RIGID_BODY_TERMS_VARIABLE",
    "MultibodyDynamics",
    "MultibodyWorkspace",
]

#: Where the float hot paths take D and b = D v̇ + C q̇ + g from: ``"tree"``, the rigid-body
#: tree read from the plant (:mod:`mm_drake.dynamics.rigid_body`), whose recursive algorithms
#: are inlined into the generated code; ``"drake"``, Drake's ``CalcMassMatrix`` and
#: ``CalcInverseDynamics``, called from it.
RIGID_BODY_TERMS = ("tree", "drake")
#: The environment variable choosing :data:`RIGID_BODY_TERMS` where ``MultibodyDynamics`` is
#: given none (default ``"tree"``). It is read when the dynamics are built, and a robot builds
#: its own once: set it before making the robot.
RIGID_BODY_TERMS_VARIABLE = "MM_DRAKE_RIGID_BODY_TERMS"


def _CheckSymbolicDynamicsWork(dynamics) -> None:
    """Raises a clear ValueError if Drake cannot compute this plant's symbolic mass matrix.

    Newer Drake releases (seen with 1.58; 1.51 works) divide by every body's mass in the
    symbolic mass matrix, which fails ("Division by zero") for a URDF with massless bodies
    (e.g. virtual links of the base's prismatic joints, an end-effector frame's link).
    """
    from importlib.metadata import version

    try:
        dynamics.CalcMassMatrix(np.zeros(dynamics.num_positions()))
    except RuntimeError as err:
        if "Division by zero" not in str(err):
            raise
        plant = dynamics.plant
        bodies = [plant.get_body(BodyIndex(i)) for i in range(1, plant.num_bodies())]
        massless = [b.name() for b in bodies if b.default_mass() == 0.0]
        raise ValueError(
            f"drake {version('drake')}'s symbolic MultibodyPlant cannot "
            f"compute the mass matrix of a plant with massless bodies ({', '.join(massless)}): "
            f"it divides by each body's mass ({err}). The symbolic dynamics need drake 1.51 or "
            "bodies with non-zero masses; mm_drake's symbolic kinematics work with any version."
        ) from None


class MultibodyWorkspace:
    """The scratch of one evaluation context of a :class:`MultibodyDynamics`: a context of its
    MultibodyPlant (with the mass scale applied and, where gravity enters the inverse dynamics
    as an applied force, the joints' damping zeroed), zero applied forces, the gravity forces'
    scratch, and the plant's functions bound for the generated hot paths.

    A system keeps one in its Drake Context (a cache entry), so two contexts never share one;
    copying a workspace (as Drake does when it clones a Context) makes a fresh one.
    """

    __slots__ = ("dynamics", "context", "forces", "set_state", "mass_matrix", "inverse_dynamics",
                 "gravity", "gravity_forces", "force_elements", "mass_scale_row")

    def __init__(self, dynamics: MultibodyDynamics) -> None:
        plant = dynamics.plant
        self.dynamics = dynamics
        # The mass scale as generated code reads it (a list of one float).
        self.mass_scale_row = [dynamics.mass_scale]
        self.context = plant.CreateDefaultContext()
        dynamics._ApplyMassScale(self.context)
        self.forces = MultibodyForces_[dynamics.scalar_type](plant)
        self.set_state = plant.SetPositionsAndVelocities
        self.mass_matrix = plant.CalcMassMatrix
        self.inverse_dynamics = plant.CalcInverseDynamics
        self.gravity = plant.CalcGravityGeneralizedForces
        # b = D v̇ + C q̇ + g in ONE inverse-dynamics pass, gravity entering it as an applied
        # force (Drake's CalcGravityGeneralizedForces is a second pass of its own), where gravity
        # is the float plant's only force element: the force elements' contribution is then
        # gravity's and the joints' damping, which eq. 7 does not have and which is zero in this
        # context (the context serves D, C q̇, g and frame kinematics only).
        self.gravity_forces = None
        self.force_elements = None
        if (dynamics.scalar_type is float and dynamics.gravity_does_work
                and plant.num_force_elements() == 1):
            for i in range(plant.num_joints()):
                joint = plant.get_joint(JointIndex(i))
                if joint.num_velocities():
                    joint.SetDampingVector(self.context, np.zeros(joint.num_velocities()))
            self.gravity_forces = MultibodyForces_[float](plant)
            self.force_elements = plant.CalcForceElementsContribution

    def __copy__(self):
        return MultibodyWorkspace(self.dynamics)

    def __deepcopy__(self, memo):
        return MultibodyWorkspace(self.dynamics)


class MultibodyDynamics:
    """D(q), C(q, q̇) q̇ and g(q) of eq. 7, and the kinematics of named frames, from a
    MultibodyPlant, in the order of a kinematic model's q.

    Args:
        plant: a finalized ``MultibodyPlant_[T]``, T float, AutoDiffXd or Expression, whose
            joints are welds, single-DOF prismatic/revolute joints or planar joints.
        end_effector: the name of the plant's frame that is the model's end-effector frame E
            (used to check that a kinematic model and these dynamics describe the same robot).
        position_order: for each coordinate of the model's q, the index of the plant position it
            is (default: the plant's own order). Must be a permutation of the plant's positions.
        mass_scale: every body's mass and inertia is this factor times the plant's default
            (model-error studies); > 0.
        rigid_body_terms: where the float hot paths (:meth:`MassMatrixAndInverseDynamics` and
            :meth:`InverseDynamics` on a float workspace, and the code generated from them) take
            D and b from: ``"tree"``, the :class:`~mm_drake.dynamics.rigid_body.RigidBodyTree`
            read from this plant (checked against it when built), its algorithms inlined into
            the generated code; ``"drake"``, Drake's calls. None: the environment variable
            ``MM_DRAKE_RIGID_BODY_TERMS``, default ``"tree"``. AutoDiffXd and symbolic dynamics
            and the checked convenience methods (:meth:`CalcMassMatrix`, ...) always call
            Drake.

    The object is immutable: :meth:`ScaleMassesAndInertias` returns a new one. It owns no
    evaluation state: every calculation writes into a :class:`MultibodyWorkspace`; the
    convenience methods (numpy arrays in, checked) take ``workspace=`` and otherwise use one
    workspace per calling thread. Arguments are 1-D arrays of n entries of the plant's scalar
    type (a float plant also takes anything ``np.asarray(x, float)`` accepts; the other plants
    also take floats, a symbolic plant also ``Variable``s); a wrong shape, NaN or inf raises
    ValueError naming the argument.
    """

    def __init__(self, plant: MultibodyPlant_, *, end_effector: str | None = None,
                 position_order: Sequence[int] | None = None, mass_scale: float = 1.0,
                 rigid_body_terms: str | None = None,
                 _gravity_does_work: bool | None = None,
                 _tree: RigidBodyTree | None = None) -> None:
        if isinstance(plant, MultibodyPlant_[float]):
            self._scalar_type = float
        elif isinstance(plant, MultibodyPlant_[AutoDiffXd]):
            self._scalar_type = AutoDiffXd
        elif isinstance(plant, MultibodyPlant_[Expression]):
            self._scalar_type = Expression
        else:
            raise ValueError(
                "plant must be a MultibodyPlant_[float], MultibodyPlant_[AutoDiffXd] or "
                f"MultibodyPlant_[Expression]; got {type(plant).__name__}"
            )
        ValidateMobileManipulatorPlant(plant, None)
        self._plant = plant
        self._n = plant.num_positions()
        self._shape = (self._n,)
        self._mass_scale = _CheckMassScale(mass_scale)
        self._end_effector = end_effector
        if end_effector is not None:
            self._GetFrame(end_effector)  # Raises for an unknown frame.
        names = PositionNames(plant)
        if position_order is None:
            order = list(range(self._n))
        else:
            order = [int(i) for i in position_order]
            if sorted(order) != list(range(self._n)):
                raise ValueError(
                    f"position_order must be a permutation of the plant's {self._n} positions "
                    f"{names}; got {list(position_order)}"
                )
        self._order = tuple(order)
        self._identity = self._order == tuple(range(self._n))
        self._position_names = tuple(names[i] for i in order)
        # Model q -> plant q: plant_q[order[i]] = q[i]; and back: q[i] = plant_q[order[i]].
        self._to_plant = np.argsort(order)
        self._from_plant = np.array(order)
        self._local = threading.local()
        self._gravity = (_GravityDoesWork(plant) if _gravity_does_work is None
                         else bool(_gravity_does_work))
        self._rigid_body_terms = _CheckRigidBodyTerms(rigid_body_terms)
        self._tree = _tree
        if self._tree is None and self._rigid_body_terms == "tree" and self._scalar_type is float:
            from mm_drake.dynamics.rigid_body import RigidBodyTree

            try:
                self._tree = RigidBodyTree.FromPlant(plant, self._order)
            except ValueError as e:
                raise ValueError(
                    f"{e} (rigid_body_terms='drake', or the environment variable "
                    f"{RIGID_BODY_TERMS_VARIABLE}=drake, uses Drake's calls instead)") from e

    # --- Accessors -------------------------------------------------------------------------
    @property
    def plant(self) -> MultibodyPlant_:
        """The MultibodyPlant (shared, never modified: evaluation state lives in workspaces)."""
        return self._plant

    def num_positions(self) -> int:
        """n, the size of q and of q̇."""
        return self._n

    @property
    def scalar_type(self) -> type:
        """``float``, ``AutoDiffXd`` or ``Expression``."""
        return self._scalar_type

    @property
    def mass_scale(self) -> float:
        """The factor of every body's mass and inertia (1.0: the description's)."""
        return self._mass_scale

    @property
    def end_effector(self) -> str | None:
        """The plant frame that is the end-effector frame E (None if not given)."""
        return self._end_effector

    @property
    def position_order(self) -> tuple[int, ...]:
        """The plant position index of each coordinate of the model's q."""
        return self._order

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The names of the model's q coordinates in the plant (joint names; a planar joint's
        three coordinates are ``<joint>_x``, ``<joint>_y``, ``<joint>_theta``)."""
        return self._position_names

    @property
    def gravity_does_work(self) -> bool:
        """False when gravity's generalized force vanishes identically for this robot (as for
        a planar base whose every revolute axis is vertical and prismatic axis horizontal:
        τ_g is exactly zero at 8 random configurations), so that the hot paths skip that Drake
        call; True otherwise. The convenience methods always include it."""
        return self._gravity

    @property
    def rigid_body_terms(self) -> str:
        """``"tree"`` or ``"drake"``: where the float hot paths take D and b from (see the
        constructor)."""
        return self._rigid_body_terms

    @property
    def rigid_body_tree(self) -> RigidBodyTree | None:
        """The :class:`~mm_drake.dynamics.rigid_body.RigidBodyTree` read from the float plant
        (unscaled; None with ``rigid_body_terms="drake"``)."""
        return self._tree

    @property
    def generated_code_key(self) -> tuple:
        """What functions generated on these dynamics depend on beyond the model: the q order,
        whether gravity does work and where D and b come from (with the tree, its fingerprint;
        not the mass scale, which comes with the workspace at run time, nor Drake's plant
        instance)."""
        if self._rigid_body_terms == "tree":
            fingerprint = None if self._tree is None else self._tree.fingerprint
            return (self._order, self._gravity, "tree", fingerprint)
        return (self._order, self._gravity)

    def _Derived(self, plant, mass_scale):
        return MultibodyDynamics(plant, end_effector=self._end_effector,
                                 position_order=self._order, mass_scale=mass_scale,
                                 rigid_body_terms=self._rigid_body_terms,
                                 _gravity_does_work=self._gravity, _tree=self._tree)

    def ToAutoDiffXd(self) -> MultibodyDynamics:
        """The same dynamics on ``plant.ToAutoDiffXd()`` (same mass scale, order, frames)."""
        if self._scalar_type is not float:
            raise ValueError(
                "ToAutoDiffXd() needs a MultibodyDynamics on a MultibodyPlant_[float]; this one "
                f"holds a MultibodyPlant_[{self._scalar_type.__name__}]."
            )
        return self._Derived(self._plant.ToAutoDiffXd(), self._mass_scale)

    def ToSymbolic(self) -> MultibodyDynamics:
        """The same dynamics on ``plant.ToSymbolic()`` (same mass scale, order, frames)."""
        if self._scalar_type is not float:
            raise ValueError(
                "ToSymbolic() needs a MultibodyDynamics on a MultibodyPlant_[float]; this one "
                f"holds a MultibodyPlant_[{self._scalar_type.__name__}]."
            )
        out = self._Derived(self._plant.ToSymbolic(), self._mass_scale)
        _CheckSymbolicDynamicsWork(out)
        return out

    def ScaleMassesAndInertias(self, factor: float) -> MultibodyDynamics:
        """These dynamics with every body's mass ``factor`` times the description's (for
        mass-error studies): a NEW object, this one is unchanged.

        Drake keeps a body's spatial inertia as its mass, centre of mass and unit inertia, so
        ``RigidBody.SetMass`` scales the rotational inertia with the mass: D(q), C(q, q̇) q̇ and
        g(q) all become ``factor`` times the description's.

        Raises:
            ValueError: ``factor`` is not a finite number > 0.
        """
        return self._Derived(self._plant, _CheckMassScale(factor))

    def _ApplyMassScale(self, context) -> None:
        if self._mass_scale == 1.0:
            return
        for i in range(self._plant.num_bodies()):
            body = self._plant.get_body(BodyIndex(i))
            if body.index() == self._plant.world_body().index():
                continue
            default_mass = body.default_mass()
            if default_mass > 0.0:
                body.SetMass(context, self._mass_scale * default_mass)

    def CreateWorkspace(self) -> MultibodyWorkspace:
        """A new workspace (a plant context of its own)."""
        return MultibodyWorkspace(self)

    def DefaultWorkspace(self) -> MultibodyWorkspace:
        """The calling thread's workspace, used by the convenience calls that are given none
        (systems never use it: each of their Contexts holds its own)."""
        return self.Workspace(None)

    def Workspace(self, workspace: MultibodyWorkspace | None = None) -> MultibodyWorkspace:
        """``workspace`` checked to be one of these dynamics', or the calling thread's if None."""
        if workspace is not None:
            if not isinstance(workspace, MultibodyWorkspace) or workspace.dynamics is not self:
                raise ValueError("workspace must come from this object's CreateWorkspace()")
            return workspace
        ws = getattr(self._local, "workspace", None)
        if ws is None:
            ws = self._local.workspace = MultibodyWorkspace(self)
        return ws

    # --- The scalar-generic interface of the equations (lists in, lists out) ----------------
    def _ToPlant(self, x):
        """[q; v] in the model's order -> a numpy array in the plant's order."""
        arr = np.array(x, dtype=float if self._scalar_type is float else object)
        if self._identity:
            return arr
        n = self._n
        return np.concatenate([arr[:n][self._to_plant], arr[n:][self._to_plant]])

    def _VdotToPlant(self, vdot):
        arr = np.array(vdot, dtype=float if self._scalar_type is float else object)
        return arr if self._identity else arr[self._to_plant]

    def MassMatrixAndInverseDynamics(self, workspace: MultibodyWorkspace | Param,
                                     x: Sequence[Scalar], vdot: Sequence[Scalar]
                                     ) -> tuple[list[list[Scalar]], list[Scalar]]:
        """(D rows, b) at the state x = [q; q̇] (model order, a list of 2n scalars), with
        b = D v̇ + C q̇ + g for the known acceleration ``vdot``: ONE write of the state and two
        Drake calls (CalcMassMatrix, CalcInverseDynamics). Drake's inverse dynamics with no
        applied forces is D v̇ + C q̇, without gravity: where gravity does work
        (:attr:`gravity_does_work`) it enters as an applied force (CalcForceElementsContribution,
        on a float plant whose only force element is gravity), else as a second pass
        (CalcGravityGeneralizedForces). In traced code, one call.

        With :attr:`rigid_body_terms` ``"tree"`` (the default), a float workspace's D and b
        come from the rigid-body tree instead (its generated function), and traced code holds
        the tree's algorithms themselves, the mass scale read from the workspace."""
        n = self._n
        if isinstance(workspace, Param):
            tape = workspace.tape
            if self._rigid_body_terms == "tree":
                return self._tree.MassMatrixAndInverseDynamics(
                    x[:n], x[n:], vdot, TRACE, gravity=self._gravity,
                    mass_scale=_TracedMassScale(workspace))
            name = "_mass_matrix_and_inverse_dynamics"
            tape.Bind(name, _MassMatrixAndInverseDynamicsCall)
            out = tape.Call(name, [workspace, x, vdot], n * n + n, rows=[n] * (n + 1))
            # D is symmetric: use its upper triangle only (Drake's is symmetric to round-off).
            D = [[out[min(i, j) * n + max(i, j)] for j in range(n)] for i in range(n)]
            return D, out[n * n:]
        ws = workspace
        if self._rigid_body_terms == "tree" and self._scalar_type is float:
            out = self._tree.MassMatrixAndInverseDynamicsFunction(self._gravity)(
                x, vdot, ws.mass_scale_row)
            return [list(out[i * n:(i + 1) * n]) for i in range(n)], list(out[n * n:])
        ws.set_state(ws.context, self._ToPlant(x))
        D = ws.mass_matrix(ws.context)
        b = _InverseDynamicsTerm(ws, self._VdotToPlant(vdot))
        if not self._identity:
            D = D[np.ix_(self._from_plant, self._from_plant)]
            b = b[self._from_plant]
        return D.tolist(), b.tolist()

    def InverseDynamics(self, workspace: MultibodyWorkspace | Param, x: Sequence[Scalar],
                        vdot: Sequence[Scalar]) -> list[Scalar]:
        """b = D v̇ + C q̇ + g at the state x = [q; q̇] (model order): one write of the state
        and ONE inverse-dynamics pass (CalcInverseDynamics; gravity as in
        :meth:`MassMatrixAndInverseDynamics`). In traced code, one call; with the rigid-body
        tree, its recursive Newton-Euler algorithm."""
        if isinstance(workspace, Param):
            tape = workspace.tape
            if self._rigid_body_terms == "tree":
                n = self._n
                return self._tree.InverseDynamics(x[:n], x[n:], vdot, TRACE,
                                                  gravity=self._gravity,
                                                  mass_scale=_TracedMassScale(workspace))
            name = "_inverse_dynamics"
            tape.Bind(name, _InverseDynamicsCall)
            return tape.Call(name, [workspace, x, vdot], self._n)
        ws = workspace
        if self._rigid_body_terms == "tree" and self._scalar_type is float:
            return list(self._tree.InverseDynamicsFunction(self._gravity)(
                x, vdot, ws.mass_scale_row))
        ws.set_state(ws.context, self._ToPlant(x))
        b = _InverseDynamicsTerm(ws, self._VdotToPlant(vdot))
        return (b if self._identity else b[self._from_plant]).tolist()

    # --- Input checks --------------------------------------------------------------------------
    def _CheckVector(self, name: str, value) -> np.ndarray:
        if self._scalar_type is float:
            try:
                array = np.asarray(value, dtype=float)
            except (TypeError, ValueError) as e:
                raise ValueError(
                    f"{name} must be a vector of {self._n} floats for a MultibodyPlant_[float]; "
                    f"could not convert {value!r}: {e}"
                ) from e
            self._CheckShape(name, array)
            if not np.all(np.isfinite(array)):
                raise ValueError(f"{name} must be finite (no NaN or inf); got {array}")
            return array
        if self._scalar_type is Expression:
            return self._CheckSymbolicVector(name, value)
        array = np.asarray(value)
        if array.dtype != object:
            try:
                array = np.asarray(value, dtype=float)
            except (TypeError, ValueError) as e:
                raise ValueError(
                    f"{name} must be a vector of AutoDiffXd or floats; got {value!r}"
                ) from e
            self._CheckShape(name, array)
            if not np.all(np.isfinite(array)):
                raise ValueError(f"{name} must be finite (no NaN or inf); got {array}")
            return np.array([AutoDiffXd(v) for v in array], dtype=object)
        self._CheckShape(name, array)
        out = np.empty(self._n, dtype=object)
        for i, entry in enumerate(array):
            if isinstance(entry, AutoDiffXd):
                entry_value = entry.value()
                out[i] = entry
            elif isinstance(entry, (float, int, np.floating, np.integer)):
                entry_value = float(entry)
                out[i] = AutoDiffXd(entry_value)
            else:
                raise ValueError(
                    f"{name}[{i}] is a {type(entry).__name__}; expected AutoDiffXd or float"
                )
            if not math.isfinite(entry_value):
                raise ValueError(f"{name}[{i}] must be finite (no NaN or inf); got {entry}")
        return out

    def _CheckSymbolicVector(self, name: str, value) -> np.ndarray:
        array = np.asarray(value, dtype=object)
        self._CheckShape(name, array)
        out = np.empty(self._n, dtype=object)
        for i, entry in enumerate(array):
            if isinstance(entry, (Expression, Variable)):
                out[i] = Expression(entry)
            elif isinstance(entry, (float, int, np.floating, np.integer)) and not isinstance(
                entry, bool
            ):
                out[i] = Expression(float(entry))
            else:
                raise ValueError(
                    f"{name}[{i}] is a {type(entry).__name__}; expected Expression, Variable or "
                    "float"
                )
            kind = out[i].get_kind()
            if kind == ExpressionKind.NaN or (
                kind == ExpressionKind.Constant and not math.isfinite(out[i].Evaluate())
            ):
                raise ValueError(f"{name}[{i}] must be finite (no NaN or inf); got {entry}")
        return out

    def _CheckShape(self, name: str, array: np.ndarray) -> None:
        if array.shape != self._shape:
            raise ValueError(
                f"{name} has shape {array.shape}; expected {self._shape} "
                f"(the coordinates {list(self._position_names)})"
            )

    def _GetFrame(self, frame_name: str):
        if not isinstance(frame_name, str) or not self._plant.HasFrameNamed(frame_name):
            names = sorted(
                {self._plant.get_frame(FrameIndex(i)).name()
                 for i in range(self._plant.num_frames())}
            )
            raise ValueError(f"No frame named {frame_name!r} in the plant; its frames: {names}")
        try:
            return self._plant.GetFrameByName(frame_name)
        except RuntimeError as e:  # The same name in several model instances.
            raise ValueError(f"Frame name {frame_name!r} is ambiguous: {e}") from e

    def _SetQ(self, ws, q, qdot=None):
        q = self._CheckVector("q", q)
        if qdot is None:
            qdot = np.zeros(self._n, dtype=q.dtype) if q.dtype != object else np.array(
                [0.0 * v for v in q], dtype=object)
        else:
            qdot = self._CheckVector("qdot", qdot)
        ws.set_state(ws.context, self._ToPlant(np.concatenate([q, qdot])))
        return ws.context

    def _FromPlantMatrix(self, M):
        return M if self._identity else M[np.ix_(self._from_plant, self._from_plant)]

    def _FromPlantVector(self, v):
        return v if self._identity else v[self._from_plant]

    # --- Dynamics (eq. 7), checked, numpy in and out ---------------------------------------
    def CalcMassMatrix(self, q: npt.ArrayLike, *,
                       workspace: MultibodyWorkspace | None = None) -> np.ndarray:
        """D(q), the n × n inertia matrix of eq. 7 (Drake's M(q), since q̇ = v)."""
        ws = self.Workspace(workspace)
        context = self._SetQ(ws, q)
        return self._FromPlantMatrix(self._plant.CalcMassMatrix(context))

    def CalcBiasTerm(self, q: npt.ArrayLike, qdot: npt.ArrayLike, *,
                     workspace: MultibodyWorkspace | None = None) -> np.ndarray:
        """C(q, q̇) q̇, the Coriolis and centrifugal term of eq. 7 (Drake's bias term)."""
        ws = self.Workspace(workspace)
        context = self._SetQ(ws, q, qdot)
        return self._FromPlantVector(self._plant.CalcBiasTerm(context))

    def CalcGravity(self, q: npt.ArrayLike, *,
                    workspace: MultibodyWorkspace | None = None) -> np.ndarray:
        """g(q) of eq. 7 in the paper's sign, g = dV/dq = −τ_g (Drake's
        ``CalcGravityGeneralizedForces`` returns τ_g)."""
        ws = self.Workspace(workspace)
        context = self._SetQ(ws, q)
        return -self._FromPlantVector(self._plant.CalcGravityGeneralizedForces(context))

    def CalcKineticEnergy(self, q: npt.ArrayLike, qdot: npt.ArrayLike, *,
                          workspace: MultibodyWorkspace | None = None) -> DrakeScalar:
        """The kinetic energy ½ q̇ᵀ D(q) q̇ (Drake's ``CalcKineticEnergy``)."""
        ws = self.Workspace(workspace)
        context = self._SetQ(ws, q, qdot)
        return self._plant.CalcKineticEnergy(context)

    def CalcPotentialEnergy(self, q: npt.ArrayLike, *,
                            workspace: MultibodyWorkspace | None = None) -> DrakeScalar:
        """The potential energy V(q) of gravity, whose gradient is g(q) = ∂V/∂q of eq. 7
        (Drake's ``CalcPotentialEnergy``: −Σ m_B g·p_WBcm, zero at the world's origin)."""
        ws = self.Workspace(workspace)
        context = self._SetQ(ws, q)
        return self._plant.CalcPotentialEnergy(context)

    def CalcInverseDynamics(self, q: npt.ArrayLike, qdot: npt.ArrayLike, qddot: npt.ArrayLike,
                            *, workspace: MultibodyWorkspace | None = None) -> np.ndarray:
        """D(q) q̈ + C(q, q̇) q̇ + g(q): the generalized force that gives the acceleration q̈
        (the left side of eq. 7), from ``CalcInverseDynamics`` (D q̈ + C q̇: Drake's inverse
        dynamics with no applied force has no gravity) minus ``CalcGravityGeneralizedForces``
        (τ_g = −g)."""
        ws = self.Workspace(workspace)
        qddot = self._CheckVector("qddot", qddot)
        context = self._SetQ(ws, q, qdot)
        tau = self._plant.CalcInverseDynamics(context, self._VdotToPlant(qddot), ws.forces)
        return self._FromPlantVector(tau - self._plant.CalcGravityGeneralizedForces(context))

    def CalcDynamicsTerms(self, q: npt.ArrayLike, qdot: npt.ArrayLike, *,
                          workspace: MultibodyWorkspace | None = None
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(D(q), C(q, q̇) q̇, g(q)) of eq. 7 from one write of q and q̇."""
        ws = self.Workspace(workspace)
        context = self._SetQ(ws, q, qdot)
        plant = self._plant
        return (self._FromPlantMatrix(plant.CalcMassMatrix(context)),
                self._FromPlantVector(plant.CalcBiasTerm(context)),
                -self._FromPlantVector(plant.CalcGravityGeneralizedForces(context)))

    def CalcCenterOfMassPositionInWorld(self, q: npt.ArrayLike, *,
                                        workspace: MultibodyWorkspace | None = None
                                        ) -> np.ndarray:
        """p_WC, the robot's centre of mass in the world at q (Drake's
        ``CalcCenterOfMassPositionInWorld``, with the workspace's masses: its mass scale
        changes none of it)."""
        ws = self.Workspace(workspace)
        context = self._SetQ(ws, q)
        return self._plant.CalcCenterOfMassPositionInWorld(context)

    # --- Kinematics ------------------------------------------------------------------------
    def CalcFramePose(self, q: npt.ArrayLike, frame_name: str | None = None, *,
                      workspace: MultibodyWorkspace | None = None) -> RigidTransform_:
        """X_WF, the pose in the world W of the frame named ``frame_name`` (default: the end
        effector E), as a ``RigidTransform_[T]``."""
        frame = self._GetFrame(self._FrameName(frame_name))
        ws = self.Workspace(workspace)
        context = self._SetQ(ws, q)
        return frame.CalcPoseInWorld(context)

    def CalcFrameJacobian(self, q: npt.ArrayLike, frame_name: str | None = None, *,
                          workspace: MultibodyWorkspace | None = None) -> np.ndarray:
        """Jq_V_WF_W, the 6 × n Jacobian of the spatial velocity of frame F's origin in W with
        respect to q̇ (model order), expressed in W: rows [ω_WF_W; v_WFo_W]. This is the
        geometric Jacobian J(q) of eq. 5 w.r.t. q̇, not B(q) = J S w.r.t. η."""
        frame = self._GetFrame(self._FrameName(frame_name))
        ws = self.Workspace(workspace)
        context = self._SetQ(ws, q)
        world = self._plant.world_frame()
        J = self._plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kQDot, frame, np.zeros(3), world, world)
        return J if self._identity else J[:, self._from_plant]

    def _FrameName(self, frame_name):
        if frame_name is not None:
            return frame_name
        if self._end_effector is None:
            raise ValueError("no frame_name given and these dynamics name no end_effector frame")
        return self._end_effector

    def __repr__(self):
        return (f"MultibodyDynamics(T={self._scalar_type.__name__}, n={self._n}, "
                f"end_effector={self._end_effector!r}, mass_scale={self._mass_scale:g})")


def _InverseDynamicsTerm(ws, vdot):
    """b = D v̇ + C q̇ + g (plant order) at the state in ``ws.context``: with gravity as an
    applied force where the workspace has it so (one pass), else Drake's inverse dynamics with
    no applied force minus τ_g = −g where gravity does work."""
    forces = ws.gravity_forces
    if forces is not None:
        ws.force_elements(ws.context, forces)
        return ws.inverse_dynamics(ws.context, vdot, forces)
    b = ws.inverse_dynamics(ws.context, vdot, ws.forces)
    if ws.dynamics.gravity_does_work:
        b = b - ws.gravity(ws.context)
    return b


# The calls of traced code on floats with Drake's terms (rigid_body_terms "drake"): the float
# path of the method itself, one implementation.
def _MassMatrixAndInverseDynamicsCall(ws, x, vdot):
    """D's rows, then b (one list of n + 1 rows): ``MassMatrixAndInverseDynamics`` on floats."""
    D, b = ws.dynamics.MassMatrixAndInverseDynamics(ws, x, vdot)
    D.append(b)
    return D


def _InverseDynamicsCall(ws, x, vdot):
    """b: ``InverseDynamics`` on floats."""
    return ws.dynamics.InverseDynamics(ws, x, vdot)


def _MassScaleRow(ws):
    """The workspace's mass scale, as traced code calls it."""
    return ws.mass_scale_row


def _TracedMassScale(workspace: Param):
    """The mass scale of the workspace a generated function is given, read at run time (one
    function serves every mass scale)."""
    tape = workspace.tape
    tape.Bind("_mass_scale", _MassScaleRow)
    return tape.Call("_mass_scale", [workspace], 1)[0]


def _CheckRigidBodyTerms(value) -> str:
    source = "rigid_body_terms"
    if value is None:
        value = os.environ.get(RIGID_BODY_TERMS_VARIABLE, "tree").strip().lower() or "tree"
        source = f"the environment variable {RIGID_BODY_TERMS_VARIABLE}"
    if value not in RIGID_BODY_TERMS:
        raise ValueError(f"{source} must be 'tree' (the rigid-body tree read from the plant, in "
                         f"the generated code) or 'drake' (Drake's calls); got {value!r}")
    return value


def _GravityDoesWork(plant, samples: int = 8) -> bool:
    """True unless Drake's gravity generalized forces are exactly zero at random
    configurations (within each joint's limits: [-π, π] for unbounded angles, [-1, 1] m for
    unbounded slides)."""
    if np.all(plant.gravity_field().gravity_vector() == 0.0):
        return False
    context = plant.CreateDefaultContext()
    low = np.array(plant.GetPositionLowerLimits(), dtype=float)
    high = np.array(plant.GetPositionUpperLimits(), dtype=float)
    low = np.where(np.isfinite(low), low, -np.pi)
    high = np.where(np.isfinite(high), high, np.pi)
    rng = np.random.default_rng(7)
    for _ in range(samples):
        q = rng.uniform(low, high)
        plant.SetPositions(context, _AsPlantScalar(plant, q))
        tau_g = plant.CalcGravityGeneralizedForces(context)
        values = np.array([v.value() if isinstance(v, AutoDiffXd) else v for v in tau_g],
                          dtype=object)
        if any(not (isinstance(v, float) and v == 0.0) for v in values.tolist()):
            return True
    return False


def _AsPlantScalar(plant, q):
    if isinstance(plant, MultibodyPlant_[float]):
        return q
    cls = AutoDiffXd if isinstance(plant, MultibodyPlant_[AutoDiffXd]) else Expression
    return np.array([cls(float(v)) for v in q], dtype=object)


def _CheckMassScale(factor) -> float:
    try:
        value = float(factor)
    except (TypeError, ValueError) as e:
        raise ValueError(f"mass scale factor must be a finite number > 0; got {factor!r}") from e
    if isinstance(factor, bool) or not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"mass scale factor must be a finite number > 0; got {factor!r}")
    return value
