"""Signed distances and their Jacobians (mm_drake.scene.distance.DistanceQuery).

Independent references: the paper robot's end effector from its kinematic model (DH, not the
query's plant) for closed-form sphere-sphere and sphere-box distances, witness points and
normals; central finite differences of d(q + t q̇) for Jd q̇ (t = 1e-6: truncation ~t² d''' and
round-off ~1e-16/t, both far below the 1e-6 relative tolerance on the closed-form paths); a
central difference of ḋ along a trajectory for d̈, whose error against Jd q̈ + Jd_dot_qdot is
the approximation's term, known in closed form for two spheres.
"""

import numpy as np
import pytest

from mm_drake.scene import Box, Cylinder, RobotCollisionGeometry, Scene, Sphere
from mm_drake.scene.distance import DistanceQuery

TIP_RADIUS = 0.03


@pytest.fixture(scope="module")
def tip(robot):
    """The paper robot with one collision shape: a sphere on its end effector's origin."""
    return RobotCollisionGeometry(robot, overrides={"end_effector": Sphere("tip", TIP_RADIUS)})


def _Q(robot, rng):
    q = rng.uniform(-1.0, 1.0, robot.model.num_positions())
    q[:2] *= 0.3
    return q


def _BoxDistanceAndNormal(p, box):
    X = box.pose()
    p_B = X.inverse().multiply(p)
    h = np.array(box.size) / 2
    closest = np.clip(p_B, -h, h)
    if np.any(np.abs(p_B) > h):
        gap = p_B - closest
        d = np.linalg.norm(gap)
        n_B = gap / d
    else:  # inside: the nearest face
        depth = h - np.abs(p_B)
        k = int(np.argmin(depth))
        d = -depth[k]
        n_B = np.zeros(3)
        n_B[k] = np.sign(p_B[k])
    return d, X.rotation().multiply(n_B)


def test_closed_form_distances_witnesses_and_normals(robot, tip):
    ball = Sphere("ball", 0.1, (0.9, 0.4, 0.3))
    block = Box("block", (0.3, 0.2, 0.25), (0.5, -0.6, 0.2), (0.3, -0.2, 0.7))
    query = DistanceQuery(robot, Scene((ball, block)), collision=tip, influence_distance=10.0)
    rng = np.random.default_rng(2)
    worst = 0.0
    for _ in range(40):
        q = _Q(robot, rng)
        result = query.Calc(q, np.zeros_like(q))
        assert result.names == ("end_effector|ball", "end_effector|block") or \
            result.names == ("end_effector|block", "end_effector|ball")
        # The end effector's origin from the kinematic model (DH), not from the plant.
        p_E = robot.model.CalcFramePoses(q)[-1].translation()
        for i, other in enumerate(result.others):
            if other == "ball":
                gap = p_E - np.array(ball.xyz)
                n = gap / np.linalg.norm(gap)
                d = np.linalg.norm(gap) - ball.radius - TIP_RADIUS
                p_Cb = np.array(ball.xyz) + ball.radius * n
            else:
                d_centre, n = _BoxDistanceAndNormal(p_E, block)
                d = d_centre - TIP_RADIUS
                p_Cb = p_E - d_centre * n
            worst = max(worst, abs(result.distance[i] - d),
                        np.max(np.abs(result.nhat_W[i] - n)),
                        np.max(np.abs(result.p_WCa[i] - (p_E - TIP_RADIUS * n))),
                        np.max(np.abs(result.p_WCb[i] - p_Cb)))
        assert np.allclose(np.linalg.norm(result.nhat_W, axis=1), 1.0, rtol=0, atol=1e-15)
    # Model and plant agree to ~1e-15 (the robot's own check); Drake's sphere-sphere and
    # sphere-box are closed forms.
    assert worst < 1e-12, worst


def _FiniteDifferenceCheck(query, q, qdot, t=1e-6):
    """(max relative error of Jd q̇ against (d(q + t q̇) − d(q − t q̇)) / 2t, max of the same
    relative to the witness points' relative speed, pairs compared)."""
    result = query.Calc(q, qdot)
    plus, minus = ({name: d for name, d in zip(r.names, r.distance)}
                   for r in (query.Calc(q + t * qdot, qdot), query.Calc(q - t * qdot, qdot)))
    worst_rate = worst_speed = 0.0
    compared = 0
    for i, name in enumerate(result.names):
        if name not in plus or name not in minus:
            continue
        fd = (plus[name] - minus[name]) / (2 * t)
        rate = result.Jd[i] @ qdot
        worst_rate = max(worst_rate, abs(rate - fd) / max(abs(fd), 1e-3))
        speed = _RelativeSpeed(query, q, qdot, result, i)
        worst_speed = max(worst_speed, abs(rate - fd) / max(speed, 1e-3))
        compared += 1
    return worst_rate, worst_speed, compared


def _RelativeSpeed(query, q, qdot, result, i):
    """|v_Ca − v_Cb| of pair i, from the query's plant (its witness points as body points)."""
    from pydrake.multibody.tree import JacobianWrtVariable

    plant, context = query.plant, query.plant_context
    query.SetState(q, qdot)
    v = plant.GetVelocities(context)
    speed = np.zeros(3)
    for link, p_W, sign in ((result.links[i], result.p_WCa[i], 1.0),
                            (result.others[i], result.p_WCb[i], -1.0)):
        if link not in query.collision.link_names:
            continue
        frame = plant.GetBodyByName(link).body_frame()
        p_B = frame.CalcPoseInWorld(context).inverse().multiply(p_W)
        J = plant.CalcJacobianTranslationalVelocity(context, JacobianWrtVariable.kV, frame,
                                                    p_B, plant.world_frame(),
                                                    plant.world_frame())
        speed += sign * (J @ v)
    return float(np.linalg.norm(speed))


def test_jacobian_against_finite_differences_closed_form(robot, tip):
    scene = Scene((Sphere("ball", 0.1, (0.9, 0.4, 0.3)),
                   Box("block", (0.3, 0.2, 0.25), (0.5, -0.6, 0.2), (0.3, -0.2, 0.7)),
                   Cylinder("post", 0.05, 1.0, (-0.4, 0.5, 0.5), (0.2, 0.1, 0.0))))
    query = DistanceQuery(robot, scene, collision=tip, influence_distance=10.0)
    rng = np.random.default_rng(4)
    worst = 0.0
    for _ in range(30):
        q = _Q(robot, rng)
        rate, _, compared = _FiniteDifferenceCheck(query, q, rng.normal(size=q.size))
        assert compared == 3
        worst = max(worst, rate)
    assert worst < 1e-6, worst


@pytest.fixture(scope="module")
def table():
    return Scene((Box("table_top", (0.8, 1.2, 0.04), (0.85, 0.1, 0.72), (0.05, 0.1, 0.3)),
                  Cylinder("post", 0.05, 1.5, (0.5, -0.6, 0.75)),
                  Sphere("ball", 0.1, (0.5, 0.4, 1.0))), "table")


def _TiagoQ(tiago, rng):
    lower, upper = tiago.position_limits()
    q = np.zeros(tiago.model.num_positions())
    q[:3] = rng.normal(size=3) * [0.05, 0.05, 0.2]
    q[3] = rng.uniform(0.0, 0.35)
    q[4:] = rng.uniform(np.maximum(lower[4:], -2.0), np.minimum(upper[4:], 2.0))
    return q


def test_tiago_jacobian_spheres_exact_and_hulls_to_gjk_accuracy(tiago, table):
    """TIAGo as sphere covers against primitive obstacles: closed forms, 1e-6 relative.
    As convex hulls: GJK's witness normals (off by up to ~1.5e-2 rad, see
    mm_drake.scene.collision) bound the error of Jd q̇ relative to the witness points'
    relative speed; 5e-2 is the bound held here."""
    collision = RobotCollisionGeometry(tiago, "spheres")
    spheres = DistanceQuery(tiago, table, collision=collision, influence_distance=0.4)
    hulls = DistanceQuery(tiago, table, influence_distance=0.4)
    rng = np.random.default_rng(6)
    worst_spheres = worst_hulls = 0.0
    compared = [0, 0]
    for _ in range(12):
        q, qdot = _TiagoQ(tiago, rng), rng.normal(size=11)
        rate, _, count = _FiniteDifferenceCheck(spheres, q, qdot)
        worst_spheres = max(worst_spheres, rate)
        compared[0] += count
        _, speed, count = _FiniteDifferenceCheck(hulls, q, qdot, t=1e-5)
        worst_hulls = max(worst_hulls, speed)
        compared[1] += count
    print(f"TIAGo Jd q̇ vs FD: spheres {worst_spheres:.2e} (relative to ḋ), hulls "
          f"{worst_hulls:.2e} (relative to |v_Ca − v_Cb|), pairs {compared}")
    assert min(compared) > 20
    assert worst_spheres < 1e-6
    assert worst_hulls < 2e-2


def test_tiago_second_derivative_within_the_approximations_bounds(tiago, table):
    """For a robot sphere (radius r, centre c, its link turning at ω) against a convex
    obstacle at distance φ = d + r from c, the exact d̈ is n̂·a_c + v_cᵀ H v_c (H the Hessian of
    the obstacle's distance field, 0 ≤ H ≤ 1/φ across n̂), the query's n̂·a_c + r|ω × n̂|²: the
    error FD − (Jd q̈ + bias) lies in [−r|ω × n̂|², |v_t|²/φ]. Measured along random TIAGo
    trajectories (sphere covers against the table's primitives)."""
    collision = RobotCollisionGeometry(tiago, "spheres")
    query = DistanceQuery(tiago, table, collision=collision, influence_distance=0.3)
    rng = np.random.default_rng(14)
    h = 1e-4
    checked, largest = 0, 0.0
    for _ in range(8):
        q0, v, a = _TiagoQ(tiago, rng), 0.5 * rng.normal(size=11), rng.normal(size=11)
        rates = []
        for t in (-h, h):
            r = query.Calc(q0 + v * t + 0.5 * a * t * t, v + a * t)
            rates.append(dict(zip(r.names, r.Jd @ (v + a * t))))
        result = query.Calc(q0, v)
        plant, context = query.plant, query.plant_context
        for i, name in enumerate(result.names):
            if name not in rates[0] or name not in rates[1]:
                continue
            fd = (rates[1][name] - rates[0][name]) / (2 * h)
            error = fd - (result.Jd[i] @ a + result.Jd_dot_qdot[i])
            label = name.split("|")[0]
            k = int(label[label.index("[") + 1:-1]) if "[" in label else 0
            radius = collision.ShapesOf(result.links[i])[k].shape.radius()
            n = result.nhat_W[i]
            c = result.p_WCa[i] + radius * n
            body = plant.GetBodyByName(result.links[i])
            V = plant.EvalBodySpatialVelocityInWorld(context, body)
            p_Bo = plant.EvalBodyPoseInWorld(context, body).translation()
            omega = V.rotational()
            v_c = V.translational() + np.cross(omega, c - p_Bo)
            v_t = v_c - (v_c @ n) * n
            phi = result.distance[i] + radius
            slack = 1e-5 * max(1.0, abs(fd))  # the central difference errs by ~h² d''''
            assert -radius * np.sum(np.cross(omega, n) ** 2) - slack <= error, name
            assert error <= v_t @ v_t / phi + slack, name
            largest = max(largest, abs(error))
            checked += 1
    print(f"TIAGo d̈ approximation error up to {largest:.3f} m/s² over {checked} pairs")
    assert checked > 50


def _SpatialVelocity(query, link):
    plant, context = query.plant, query.plant_context
    V = plant.EvalBodySpatialVelocityInWorld(context, plant.GetBodyByName(link))
    return V.rotational(), V.translational()


def test_second_derivative_and_the_approximation_error(robot, tip):
    """d̈ from a central difference of ḋ along q(t) = q0 + v t + a t²/2, against
    Jd q̈ + Jd_dot_qdot. For the tip sphere (radius r, centre c) against a fixed ball (centre
    b), the exact d̈ adds E = |v_t|²/|c − b| − r |ω × n̂|² (v_t: the centre's velocity across
    n̂; ω: the tip link's angular velocity): the error must be E."""
    ball = Sphere("ball", 0.1, (0.9, 0.4, 0.3))
    query = DistanceQuery(robot, Scene((ball,)), collision=tip, influence_distance=10.0)
    rng = np.random.default_rng(8)
    h = 1e-4
    worst, largest = 0.0, 0.0
    for _ in range(20):
        q0, v, a = _Q(robot, rng), rng.normal(size=5), rng.normal(size=5)
        rate = [query.Calc(q0 + v * t + 0.5 * a * t * t, v + a * t).Jd[0] @ (v + a * t)
                for t in (-h, h)]
        fd = (rate[1] - rate[0]) / (2 * h)
        result = query.Calc(q0, v)
        approx = result.Jd[0] @ a + result.Jd_dot_qdot[0]
        omega, v_c = _SpatialVelocity(query, "end_effector")
        n = result.nhat_W[0]
        p_c = result.p_WCa[0] + TIP_RADIUS * n
        v_t = v_c - (v_c @ n) * n
        E = v_t @ v_t / np.linalg.norm(p_c - ball.xyz) - TIP_RADIUS * np.sum(np.cross(omega,
                                                                                       n) ** 2)
        # The central difference errs by ~h² d'''' (here below 1e-7 relative).
        worst = max(worst, abs(fd - (approx + E)) / max(1.0, abs(fd)))
        largest = max(largest, abs(fd - approx) / max(1.0, abs(fd)))
    print(f"d̈: |FD − (Jd q̈ + bias + E)| <= {worst:.1e}; the approximation's error "
          f"|FD − (Jd q̈ + bias)| up to {largest:.2f} (relative to max(1, |d̈|))")
    assert worst < 1e-6
    assert largest > 1e-2  # the neglected term is there, and E accounts for it


def test_self_collision_pair_moves_both_points(robot):
    collision = RobotCollisionGeometry(robot, overrides={
        "end_effector": Sphere("tip", TIP_RADIUS),
        "base_link": Sphere("deck", 0.12, (0.1, 0.05, 0.3))})
    query = DistanceQuery(robot, Scene(()), collision=collision, influence_distance=10.0,
                          self_collision_pairs=[("end_effector", "base_link")])
    plant = robot.MakeMultibodyPlant()
    context = plant.CreateDefaultContext()
    order = robot.PlantPositionOrder(plant)
    rng = np.random.default_rng(9)
    worst_d = worst_rate = 0.0
    for _ in range(20):
        q, qdot = _Q(robot, rng), rng.normal(size=5)
        result = query.Calc(q, qdot)
        assert result.names == ("end_effector|base_link",) and result.self_collision.all()
        positions = np.zeros(plant.num_positions())
        positions[order] = q
        plant.SetPositions(context, positions)
        # The two centres from another plant of the robot (its own MakeMultibodyPlant).
        c_tip = plant.GetFrameByName("end_effector").CalcPoseInWorld(context).translation()
        c_deck = plant.GetFrameByName("base_link").CalcPoseInWorld(context).multiply(
            [0.1, 0.05, 0.3])
        d = np.linalg.norm(c_tip - c_deck) - TIP_RADIUS - 0.12
        worst_d = max(worst_d, abs(result.distance[0] - d))
        assert np.allclose(result.nhat_W[0], (c_tip - c_deck) / np.linalg.norm(c_tip - c_deck),
                           rtol=0, atol=1e-12)
        rate, _, _ = _FiniteDifferenceCheck(query, q, qdot)
        worst_rate = max(worst_rate, rate)
    assert worst_d < 1e-12 and worst_rate < 1e-6, (worst_d, worst_rate)


def test_pairs_filters_and_influence(tiago):
    scene = Scene((Box("table_top", (0.8, 1.2, 0.04), (0.8, 0.0, 0.72)),
                   Box("crate", (0.3, 0.3, 0.3), (0.8, 0.0, 0.85)),  # overlaps the table
                   Box("floor", (5.0, 5.0, 0.1), (0.0, 0.0, -0.05))), "room")
    pair = ("arm_6_link", "base_link")
    query = DistanceQuery(tiago, scene, influence_distance=0.3, self_collision_pairs=[pair],
                          ignored_pairs=[("*", "floor")])
    wide = DistanceQuery(tiago, scene, influence_distance=2.0, self_collision_pairs=[pair],
                         ignored_pairs=[("*", "floor")])
    floor = DistanceQuery(tiago, scene, influence_distance=0.3)
    links = set(query.collision.link_names)
    rng = np.random.default_rng(12)
    seen_self = 0
    for _ in range(15):
        q = _TiagoQ(tiago, rng)
        q[6] = rng.uniform(-2.0, -0.5)  # arm_3 folded toward the base now and then
        result = query.Calc(q, np.zeros(11))
        assert len(set(result.names)) == len(result.names)
        assert np.all(result.distance <= 0.3)
        for name, link, other, is_self in zip(result.names, result.links, result.others,
                                              result.self_collision):
            assert link in links and other != "floor"
            if is_self:
                assert (link, other) == pair and name.startswith("arm_6_link|base_link")
                seen_self += 1
            else:
                assert other in ("table_top", "crate")
        # The pairs within 0.3 m are those of a wider query that are within 0.3 m.
        far = wide.Calc(q, np.zeros(11))
        near = {n: d for n, d in zip(far.names, far.distance) if d <= 0.3}
        assert set(near) == set(result.names)
        assert np.allclose([near[n] for n in result.names], result.distance, rtol=0,
                           atol=1e-12)
        # Without ignoring it, the floor pairs with the wheels and casters (it touches them).
        touching = {o for o in floor.Calc(q, np.zeros(11)).others}
        assert "floor" in touching
    assert seen_self > 0


def test_closest_pair_per_link(tiago, table):
    collision = RobotCollisionGeometry(tiago, "spheres")
    every = DistanceQuery(tiago, table, collision=collision, influence_distance=0.3)
    closest = DistanceQuery(tiago, table, collision=collision, influence_distance=0.3,
                            closest_per_link=True)
    rng = np.random.default_rng(15)
    for _ in range(5):
        q, qdot = _TiagoQ(tiago, rng), rng.normal(size=11)
        full, short = every.Calc(q, qdot), closest.Calc(q, qdot)
        keys = list(zip(short.links, short.others))
        assert len(set(keys)) == len(keys) and set(keys) == set(zip(full.links, full.others))
        for i, key in enumerate(keys):
            rows = [j for j, other in enumerate(zip(full.links, full.others)) if other == key]
            j = min(rows, key=lambda j: full.distance[j])
            assert short.names[i] == full.names[j]
            for field in ("distance", "p_WCa", "p_WCb", "nhat_W", "Jd", "Jd_dot_qdot"):
                np.testing.assert_array_equal(getattr(short, field)[i], getattr(full, field)[j])
    with pytest.raises(ValueError, match="closest_per_link must be True or False"):
        DistanceQuery(tiago, table, closest_per_link="yes")


def test_velocities_are_qdot_in_the_query_plant(tiago):
    query = DistanceQuery(tiago, Scene(()))
    plant = query.plant
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(13)
    for _ in range(5):
        plant.SetPositions(context, rng.uniform(-2, 2, plant.num_positions()))
        v = rng.normal(size=plant.num_velocities())
        assert np.array_equal(plant.MapVelocityToQDot(context, v), v)
        assert np.array_equal(plant.MapQDotToVelocity(context, v), v)
    assert plant.num_positions() == plant.num_velocities() == query.num_positions() == 11


def test_empty_result_and_repr(tiago, table):
    query = DistanceQuery(tiago, table, influence_distance=0.0)
    result = query.Calc(np.zeros(11), np.zeros(11))
    assert len(result) == 0 and result.Jd.shape == (0, 11) and result.Closest() == np.inf
    assert "TIAGo" in repr(query) and "3 obstacles" in repr(query)


@pytest.mark.parametrize("call, message", [
    (lambda q, t: q.Calc(np.zeros(10), np.zeros(11)), r"q must have shape \(11,\)"),
    (lambda q, t: q.Calc(np.zeros(11), np.zeros((11, 1))), r"qdot must have shape \(11,\)"),
    (lambda q, t: q.Calc(np.r_[np.nan, np.zeros(10)], np.zeros(11)), "q must be finite"),
    (lambda q, t: q.Calc(np.zeros(11), ["a"] * 11), "qdot must be 11 real numbers"),
    (lambda q, t: DistanceQuery(t, Scene(()), self_collision_pairs=[("arm_1_link", "arm_9")]),
     "has no link 'arm_9'; its links: "),
    (lambda q, t: DistanceQuery(t, Scene(()), self_collision_pairs=[("arm_1_link",
                                                                     "arm_2_link")]),
     "joined by a joint or welded together"),
    (lambda q, t: DistanceQuery(t, Scene(()), self_collision_pairs=[("arm_1_link",
                                                                     "arm_1_link")]),
     "pairs a link with itself"),
    (lambda q, t: DistanceQuery(t, Scene(()), self_collision_pairs=[("arm_1_link",
                                                                     "arm_7_link")]),
     "link 'arm_7_link' has no collision shape"),
    (lambda q, t: DistanceQuery(t, Scene(()), self_collision_pairs=["ab"]),
     "each pair must be two names"),
    (lambda q, t: DistanceQuery(t, Scene(()), influence_distance=-0.1),
     "influence_distance must be >= 0"),
    (lambda q, t: DistanceQuery(t, Scene(()), ignored_pairs=[("*", "floor")]),
     "has no obstacle 'floor'"),
    (lambda q, t: DistanceQuery(t, "scene"), "scene must be an mm_drake.scene.Scene"),
])
def test_bad_inputs(tiago, table, call, message):
    query = DistanceQuery(tiago, table)
    with pytest.raises(ValueError, match=message):
        call(query, tiago)


def test_collision_of_another_robot_is_refused(tiago, robot):
    with pytest.raises(ValueError, match="collision describes robot"):
        DistanceQuery(tiago, Scene(()), collision=RobotCollisionGeometry(robot))
