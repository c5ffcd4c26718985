"""Signed distances between a robot and a scene, with their Jacobians: what a whole-body
controller keeps positive.

:class:`DistanceQuery` builds its own continuous float ``MultibodyPlant`` (time step 0) and
``SceneGraph`` holding the robot (``robot.AddToPlant``), its collision geometry
(:class:`~mm_drake.scene.collision.RobotCollisionGeometry`: the URDF's primitives and the
substitutes for the meshes Drake cannot use; the shapes Drake parsed itself lose their
proximity role, so each shape counts once) and the scene's obstacles (anchored to the world).
Collision filters leave only

- robot–obstacle pairs (obstacles are anchored: SceneGraph never pairs two of them), less the
  ``ignored_pairs`` (link, obstacle) given (e.g. the base against a floor it stands on: the
  query adds no floor of its own);
- the chosen ``self_collision_pairs`` (link, link), none by default.

For one state (q, q̇) of the robot's model, :meth:`DistanceQuery.Calc` returns a
:class:`DistanceResult` of the N pairs closer than ``influence_distance``: for pair i with the
witness point Ca on the robot link (the first link of a self pair) and Cb on the obstacle (the
second link),

- ``distance[i]`` = d (m, negative when they overlap), ``p_WCa[i]``, ``p_WCb[i]`` (m, in W),
- ``nhat_W[i]`` the unit normal from the obstacle toward the link (from Cb toward Ca; d n̂ =
  p_WCa − p_WCb),
- ``Jd[i]``: ḋ = Jd q̇ with q̇ in the model's q order. With n̂ fixed and Ca, Cb taken as points
  of their bodies, ḋ = n̂ᵀ(v_WCa − v_WCb) = n̂ᵀ(J_Ca − J_Cb) q̇: exact for smooth shapes (the
  normal turns perpendicular to itself, p_WCa − p_WCb = d n̂ is along it, and a witness point
  slides along its surface, perpendicular to n̂), and Drake's translational Jacobians are taken
  with respect to v, which is q̇ for these plants (checked when the query is built:
  ``MapVelocityToQDot`` is the identity);
- ``Jd_dot_qdot[i]``: the bias with d̈ ≈ Jd q̈ + Jd_dot_qdot, n̂ᵀ(a_bias_Ca − a_bias_Cb) from the
  witness points' bias accelerations as body-fixed points (``CalcBiasTranslationalAcceleration``
  with respect to v). The approximation: the normal's turning and the witness points' sliding
  are left out. The exact d̈ adds ṅᵀ(v_Ca − v_Cb) and the sliding terms, of the order of the
  relative tangential speed squared over the radius of curvature of the distance. For a robot
  sphere (radius r, centre c, its link turning at ω) against a fixed convex obstacle at φ = d +
  r from c, the error d̈ − (Jd q̈ + Jd_dot_qdot) is v_cᵀ H v_c − r|ω × n̂|² (H the Hessian of the
  obstacle's distance field, between 0 and 1/φ across n̂), so it lies in [−r|ω × n̂|²,
  |v_t|²/φ]; for two spheres, |v_t|²/|c − b| − r|ω × n̂|² exactly
  (tests/test_scene_distance.py checks both). It is quadratic in the speeds: a controller
  that bounds d̈ through this row should keep a margin for it.

Accuracy (see :mod:`mm_drake.scene.collision`): a sphere against a sphere, box, cylinder or
capsule is computed in closed form, exact to round-off; any pair with a convex hull, box–box,
box–cylinder, ... by FCL's GJK/EPA, whose distances are a few µm too large and whose normals
(so the rows Jd) are off by up to ~1e-2 rad; sphere covers (``RobotCollisionGeometry(robot,
"spheres")``) against primitive obstacles avoid it. A pair whose shapes just touch (|d| < 1e-14
on the GJK path) has no normal: its ``nhat_W``, ``Jd`` and ``Jd_dot_qdot`` rows are NaN.

Every call reuses the one diagram context: nothing is rebuilt, and only the pairs within the
influence distance are read (Drake's broad phase culls the rest). A DistanceQuery is not safe
to share between threads (it writes its context); make one per thread.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, Role
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder

from mm_drake.robots.robot import Robot
from mm_drake.scene.collision import RobotCollisionGeometry
from mm_drake.scene.scene import Scene
from mm_drake.validation import NonNegative

if TYPE_CHECKING:
    import numpy.typing as npt
    from pydrake.geometry import SceneGraph
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.systems.framework import Context

__all__ = ["DistanceQuery", "DistanceResult"]

_KV = JacobianWrtVariable.kV


@dataclass(frozen=True)
class DistanceResult:
    """The N pairs within the influence distance at one (q, q̇) (see the module docstring).

    Attributes:
        names: ``"<link>|<obstacle>"`` (or ``"<link a>|<link b>"``), N labels, one per pair of
            shapes: a link of several shapes is named ``"<link>[k]"``, k its shape's index in
            ``RobotCollisionGeometry.ShapesOf(link)``.
        links: the robot link of each pair (the first link of a self pair).
        others: the obstacle (or the second link) of each pair.
        distance: (N,) signed distances [m].
        p_WCa, p_WCb: (N, 3) witness points in W [m] (Ca on ``links``, Cb on ``others``).
        nhat_W: (N, 3) unit normals from Cb's shape toward Ca's.
        Jd: (N, n) rows with ḋ = Jd q̇ [m/rad or m/m], q̇ in the model's q order.
        Jd_dot_qdot: (N,) the bias of d̈ ≈ Jd q̈ + Jd_dot_qdot [m/s²].
        self_collision: (N,) booleans, True for a robot–robot pair.
    """

    names: tuple[str, ...]
    links: tuple[str, ...]
    others: tuple[str, ...]
    distance: np.ndarray
    p_WCa: np.ndarray
    p_WCb: np.ndarray
    nhat_W: np.ndarray
    Jd: np.ndarray
    Jd_dot_qdot: np.ndarray
    self_collision: np.ndarray

    def __len__(self):
        return len(self.names)

    def Closest(self) -> float:
        """The smallest distance [m] (inf when no pair is within the influence distance)."""
        return float(self.distance.min()) if len(self.names) else math.inf


@dataclass(frozen=True)
class _Side:
    """One geometry of the query: its label (see ``DistanceResult.names``), its link (or
    obstacle), its body and frame (None: an
    obstacle), X_BG (p_BG, R_BG) in the body's frame (an obstacle's: X_WG), its GeometryId
    and its index among the query's geometries."""

    label: str
    link: str
    body: object | None
    frame: object | None
    p_BG: np.ndarray
    R_BG: np.ndarray
    geometry_id: object
    index: int


def _PairNames(pairs, what, known):
    out = []
    if isinstance(pairs, (str, bytes)):
        raise ValueError(f"{what} must be a sequence of (name, name) pairs; got {pairs!r}")
    for pair in pairs:
        if isinstance(pair, (str, bytes)) or not isinstance(pair, Sequence) or len(pair) != 2:
            raise ValueError(f"{what}: each pair must be two names; got {pair!r}")
        out.append((pair[0], pair[1]))
    return out


class DistanceQuery:
    """Signed distances between a robot and a scene, with Jacobians (see the module
    docstring).

    Args:
        robot: the robot (its q is the model's q: ``robot.PlantPositionOrder`` maps it to the
            plant's positions).
        scene: the :class:`~mm_drake.scene.scene.Scene` (may be empty).
        self_collision_pairs: (link, link) pairs of the robot to report as well; links not
            joined by a joint and not welded together, each with collision shapes.
        influence_distance: pairs farther apart than this [m] are not reported (>= 0).
        collision: the robot's :class:`RobotCollisionGeometry` (default: its convex-hull
            substitutes, ``RobotCollisionGeometry(robot)``).
        ignored_pairs: (link, obstacle) pairs never reported; the link ``"*"`` stands for
            every link (e.g. ``("*", "floor")``: the scene's floor is ignored).
        closest_per_link: report, of a link's shapes (a sphere cover's spheres, a torso's
            boxes), only the closest pair to each obstacle (and to the other link of a self
            pair), computing Jacobians for those alone: fewer rows, at the price of a row whose
            witness shape can switch from one call to the next.

    Raises:
        ValueError: a bad argument (naming it and what is expected): an unknown link or
            obstacle name (listing the valid ones), a link without collision shapes in a pair,
            a pair Drake filters (adjacent or welded links), a negative influence distance, a
            plant whose velocities are not q̇.
    """

    def __init__(self, robot: Robot, scene: Scene, *,
                 self_collision_pairs: Sequence[tuple[str, str]] = (),
                 influence_distance: float = 0.3,
                 collision: RobotCollisionGeometry | None = None,
                 ignored_pairs: Sequence[tuple[str, str]] = (),
                 closest_per_link: bool = False) -> None:
        if not isinstance(robot, Robot):
            raise ValueError(f"robot must be an mm_drake Robot; got {type(robot).__name__}")
        if not isinstance(scene, Scene):
            raise ValueError(f"scene must be an mm_drake.scene.Scene; got "
                             f"{type(scene).__name__}")
        self.influence_distance = NonNegative("influence_distance", influence_distance, "m",
                                              owner="DistanceQuery")
        if collision is None:
            collision = RobotCollisionGeometry(robot)
        if not isinstance(collision, RobotCollisionGeometry):
            raise ValueError(f"collision must be a RobotCollisionGeometry; got "
                             f"{type(collision).__name__}")
        if collision.robot is not robot:
            raise ValueError(f"collision describes robot {collision.robot.name!r}, not the "
                             f"robot {robot.name!r} given")
        self.robot, self.scene, self.collision = robot, scene, collision
        links = collision.link_names
        with_shapes = set(collision.links)
        self_pairs = _PairNames(self_collision_pairs, "self_collision_pairs", links)
        for a, b in self_pairs:
            for link in (a, b):
                if link not in links:
                    raise ValueError(f"self_collision_pairs: robot {robot.name!r} has no link "
                                     f"{link!r}; its links: {list(links)}")
                if link not in with_shapes:
                    raise ValueError(f"self_collision_pairs: link {link!r} has no collision "
                                     f"shape; links with shapes: {list(collision.links)}")
            if a == b:
                raise ValueError(f"self_collision_pairs: ({a!r}, {b!r}) pairs a link with "
                                 "itself")
        ignored = _PairNames(ignored_pairs, "ignored_pairs", links)
        for link, obstacle in ignored:
            if link != "*" and link not in links:
                raise ValueError(f"ignored_pairs: robot {robot.name!r} has no link {link!r}; "
                                 f"its links: {list(links)} (or '*', every link)")
            if obstacle not in scene.names:
                raise ValueError(f"ignored_pairs: scene {scene.name!r} has no obstacle "
                                 f"{obstacle!r}; its obstacles: {list(scene.names)}")
        self.self_collision_pairs = tuple(self_pairs)
        self.ignored_pairs = tuple(ignored)
        if not isinstance(closest_per_link, bool):
            raise ValueError(f"closest_per_link must be True or False; got {closest_per_link!r}")
        self.closest_per_link = closest_per_link
        self._Build()

    # ---- building ------------------------------------------------------------------------------
    def _Build(self):
        robot = self.robot
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        instance = robot.AddToPlant(plant)
        # The shapes Drake parsed stand for the links in the collision geometry already (or
        # were overridden): they lose their proximity role, so that each shape counts once.
        source = plant.get_source_id()
        for index in plant.GetBodyIndices(instance):
            for geometry_id in plant.GetCollisionGeometriesForBody(plant.get_body(index)):
                scene_graph.RemoveRole(source, geometry_id, Role.kProximity)
        robot_ids = self.collision.AddToPlant(plant, instance)
        scene_ids = self.scene.AddToPlant(plant, collision=True, visual=False)
        plant.Finalize()
        order = robot.PlantPositionOrder(plant)
        if sorted(order) != list(range(plant.num_positions())):
            raise ValueError(f"the plant of {robot.name!r} has positions {plant.num_positions()} "
                             f"that the model's q does not all set (order {order})")
        self._CheckVelocitiesAreQdot(plant)
        inspector = scene_graph.model_inspector()
        by_link: dict[str, list] = {}
        for geometry_id, link in robot_ids.items():
            by_link.setdefault(link, []).append(geometry_id)
        for a, b in self.self_collision_pairs:
            if all(inspector.CollisionFiltered(ga, gb) for ga in by_link[a] for gb in by_link[b]):
                raise ValueError(f"self_collision_pairs: links {a!r} and {b!r} are joined by a "
                                 "joint or welded together (Drake filters such pairs: their "
                                 "shapes meet at the joint)")
        manager = scene_graph.collision_filter_manager()
        everything = GeometrySet(list(robot_ids))
        declaration = CollisionFilterDeclaration().ExcludeWithin(everything)
        for a, b in self.self_collision_pairs:
            declaration.AllowBetween(GeometrySet(by_link[a]), GeometrySet(by_link[b]))
        for link, obstacle in self.ignored_pairs:
            ids = list(robot_ids) if link == "*" else by_link.get(link, [])
            if ids:
                declaration.ExcludeBetween(GeometrySet(ids),
                                           GeometrySet([scene_ids.collision[obstacle]]))
        manager.Apply(declaration)
        diagram = builder.Build()
        context = diagram.CreateDefaultContext()
        self._diagram, self._context = diagram, context
        self._plant, self._scene_graph = plant, scene_graph
        self._plant_context = plant.GetMyMutableContextFromRoot(context)
        self._query_port = plant.get_geometry_query_input_port()
        self._order = np.array(order, dtype=np.intp)
        self._n = len(order)
        self._nq = plant.num_positions()
        self._x = np.zeros(plant.num_positions() + plant.num_velocities())
        self._sides = {}
        self._side_list = []

        def Add(label, body, X, geometry_id, link):
            side = _Side(label, link, body, None if body is None else body.body_frame(),
                         np.array(X.translation()), np.array(X.rotation().matrix()),
                         geometry_id, len(self._side_list))
            self._side_list.append(side)
            self._sides[geometry_id.get_value()] = side

        shape_count = {link: len(ids) for link, ids in by_link.items()}
        seen: dict[str, int] = {}
        for geometry_id, link in robot_ids.items():
            # A link's shapes are told apart by their index: "<link>[k]" (a link of one shape:
            # its name).
            k = seen[link] = seen.get(link, -1) + 1
            label = link if shape_count[link] == 1 else f"{link}[{k}]"
            # A plant's geometry is posed in its body's frame.
            Add(label, plant.GetBodyByName(link, instance),
                inspector.GetPoseInFrame(geometry_id), geometry_id, link)
        for name, geometry_id in scene_ids.collision.items():
            # Anchored geometry is posed in the world frame.
            Add(name, None, inspector.GetPoseInFrame(geometry_id), geometry_id, name)
        empty = np.empty((0, 3))
        self._empty = DistanceResult((), (), (), np.empty(0), empty, empty.copy(),
                                     empty.copy(), np.empty((0, self._n)), np.empty(0),
                                     np.empty(0, dtype=bool))
        self._self_first = {}
        for a, b in self.self_collision_pairs:
            self._self_first[(a, b)] = self._self_first[(b, a)] = a
        self._world = plant.world_frame()
        self.robot_geometry_ids = dict(robot_ids)
        self.obstacle_geometry_ids = dict(scene_ids.collision)

    @staticmethod
    def _CheckVelocitiesAreQdot(plant):
        if plant.num_positions() != plant.num_velocities():
            raise ValueError(f"the plant has {plant.num_positions()} positions but "
                             f"{plant.num_velocities()} velocities; the distance Jacobians "
                             "need v = q̇")
        context = plant.CreateDefaultContext()
        rng = np.random.default_rng(1)
        plant.SetPositions(context, rng.uniform(-1.0, 1.0, plant.num_positions()))
        v = rng.uniform(-1.0, 1.0, plant.num_velocities())
        qdot = plant.MapVelocityToQDot(context, v)
        if not np.allclose(qdot, v, rtol=0.0, atol=1e-14):
            raise ValueError("the plant's q̇ is not its v (MapVelocityToQDot is not the "
                             "identity); the distance Jacobians need v = q̇")

    # ---- what it holds ---------------------------------------------------------------------------
    @property
    def plant(self) -> MultibodyPlant:
        """The query's own MultibodyPlant (finalized; do not change it)."""
        return self._plant

    @property
    def scene_graph(self) -> SceneGraph:
        return self._scene_graph

    @property
    def plant_context(self) -> Context:
        """The plant's context inside the query's diagram context, as the last Calc left it."""
        return self._plant_context

    def num_positions(self) -> int:
        return self._n

    def _State(self, name, value):
        try:
            x = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"DistanceQuery.Calc: {name} must be {self._n} real numbers "
                             f"{list(self.robot.model.position_names())}; got {value!r}") \
                from None
        if x.shape != (self._n,):
            raise ValueError(f"DistanceQuery.Calc: {name} must have shape ({self._n},), the "
                             f"model's coordinates {list(self.robot.model.position_names())}; "
                             f"got shape {x.shape}")
        if not np.isfinite(x).all():
            raise ValueError(f"DistanceQuery.Calc: {name} must be finite; got {x.tolist()}")
        return x

    # ---- the query -------------------------------------------------------------------------------
    def SetState(self, q: npt.ArrayLike, qdot: npt.ArrayLike) -> None:
        """Writes the model's (q, q̇) into the query's plant context (checked)."""
        q = self._State("q", q)
        qdot = self._State("qdot", qdot)
        x = self._x
        x[self._order] = q
        x[self._nq + self._order] = qdot
        self._plant.SetPositionsAndVelocities(self._plant_context, x)

    def Calc(self, q: npt.ArrayLike, qdot: npt.ArrayLike) -> DistanceResult:
        """The pairs within the influence distance at (q, q̇) (see the module docstring).

        Raises:
            ValueError: q or qdot not of shape (n,) or not finite.
        """
        self.SetState(q, qdot)
        plant, context = self._plant, self._plant_context
        query = self._query_port.Eval(context)
        pairs = query.ComputeSignedDistancePairwiseClosestPoints(self.influence_distance)
        sides, first, world = self._sides, self._self_first, self._world
        if self.closest_per_link and len(pairs) > 1:
            # The closest pair of shapes of each (link, obstacle) or self pair.
            best = {}
            for pair in pairs:
                a, b = sides[pair.id_A.get_value()].link, sides[pair.id_B.get_value()].link
                key = (a, b) if a <= b else (b, a)
                kept = best.get(key)
                if kept is None or pair.distance < kept.distance:
                    best[key] = pair
            pairs = list(best.values())
        count = len(pairs)
        if count == 0:
            return self._empty
        names, links, others = [], [], []
        distance = np.empty(count)
        nhat = np.empty((count, 3))
        p_WCa = np.empty((count, 3))
        p_WCb = np.empty((count, 3))
        Jd = np.empty((count, self._nq))
        bias = np.empty(count)
        is_self = np.zeros(count, dtype=bool)
        Jacobian = plant.CalcJacobianTranslationalVelocity
        Bias = plant.CalcBiasTranslationalAcceleration
        for k, pair in enumerate(pairs):
            A, B = sides[pair.id_A.get_value()], sides[pair.id_B.get_value()]
            pa, pb, n, d = pair.p_ACa, pair.p_BCb, pair.nhat_BA_W, pair.distance
            if A.body is None or (B.body is not None and
                                  first[(A.link, B.link)] == B.link):
                A, B, pa, pb, n = B, A, pb, pa, -n
            names.append(A.label + "|" + B.label)
            links.append(A.link)
            others.append(B.link)
            distance[k] = d
            nhat[k] = n
            # The witness points in their bodies' frames (an obstacle's X_BG is X_WG: anchored
            # geometry), and as body points their Jacobians and bias accelerations.
            p_BCa = A.R_BG @ pa + A.p_BG
            J = Jacobian(context, _KV, A.frame, p_BCa, world, world)
            a = Bias(context, _KV, A.frame, p_BCa, world, world)[:, 0]
            p_BCb = B.R_BG @ pb + B.p_BG
            if B.body is None:
                p_WCb[k] = p_BCb
            else:
                is_self[k] = True
                p_WCb[k] = query.GetPoseInWorld(B.geometry_id).multiply(pb)
                J = J - Jacobian(context, _KV, B.frame, p_BCb, world, world)
                a = a - Bias(context, _KV, B.frame, p_BCb, world, world)[:, 0]
            Jd[k] = n @ J
            bias[k] = n @ a
        # d n̂ = p_WCa − p_WCb (Drake's witness points and normal; see the docstring).
        np.multiply(distance[:, None], nhat, out=p_WCa)
        p_WCa += p_WCb
        return DistanceResult(tuple(names), tuple(links), tuple(others), distance, p_WCa,
                              p_WCb, nhat, Jd[:, self._order], bias, is_self)

    def __repr__(self):
        return (f"DistanceQuery({self.robot.name!r}, scene {self.scene.name!r}: "
                f"{len(self.robot_geometry_ids)} robot shapes, {len(self.scene)} obstacles, "
                f"{len(self.self_collision_pairs)} self pairs, influence "
                f"{self.influence_distance:g} m)")

