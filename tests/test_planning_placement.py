"""Where the base should stand (issue 15, must show 5): for three targets on a table,
PlaceBase's optimum reaches every target (Drake's MultibodyPlant on the URDF, not the model's
kinematics), inside the joint limits, clear of the table (a distance query of its own, with the
controller's convex-hull geometry), and scores better than the best cell of the grid it started
from, for both measures it optimizes; the inverse-reachability grid at scale (≥ 2 000 cells in
one call, chunked or not the same); BasePlacementMap is that grid's one-target case; bad input
refused or reported."""

import math
import time

import numpy as np
import pytest

from mm_drake.analysis.placement import BasePlacementMap
from mm_drake.planning import PlaceBase, PlacementGrid, PlanningError, PositionGoals, Reach
from mm_drake.planning.placement import ArmManipulability, RelativeJointMargin
from mm_drake.robots import Tiago
from mm_drake.scene import Box, DistanceQuery, Scene

#: A table 0.72 m high whose front edge is at x = 1.05 m, and three targets 0.2 m above it,
#: 0.1-0.2 m in from the edge, 0.6 m apart side to side: one base pose must serve all three.
TABLE = Scene((Box("table", size=(0.8, 1.2, 0.72), xyz=(1.45, 0.0, 0.36)),), name="table")
TARGETS = np.array([[1.15, -0.3, 0.95], [1.25, 0.0, 0.92], [1.15, 0.3, 0.95]])
#: The grid: 10 x 9 base positions, 0.1 m x 0.15 m apart, in front of the table.
XS = np.linspace(0.0, 0.9, 10)
YS = np.linspace(-0.6, 0.6, 9)
D_MIN = 0.05


@pytest.fixture(scope="module")
def tiago():
    return Tiago()


@pytest.fixture(scope="module")
def placements(tiago):
    """PlaceBase for each measure, one start each (the grid's best cell)."""
    out = {}
    for score in ("manipulability", "margin"):
        start = time.perf_counter()
        out[score] = PlaceBase(tiago, TARGETS, XS, YS, scene=TABLE, starts=1, score=score,
                               minimum_distance=D_MIN)
        p = out[score]
        print(f"\nPlaceBase ({score}): {time.perf_counter() - start:.1f} s (grid "
              f"{p.grid_seconds:.2f} s, optimization {p.seconds:.1f} s: {p.reach.attempts}); "
              f"score {p.score:.6f} against the grid's best {p.grid_best:.6f} at cell "
              f"{p.grid_best_index}; base {np.round(p.base, 4).tolist()}; clearance "
              f"{p.reach.min_distance:.4f} m")
    return out


def _DrakeKinematics(robot):
    """FK and the arm's translational Jacobian from Drake's MultibodyPlant of the URDF."""
    from pydrake.multibody.tree import JacobianWrtVariable

    plant = robot.MakeMultibodyPlant()
    context = plant.CreateDefaultContext()
    order = robot.PlantPositionOrder(plant)
    frame = plant.GetFrameByName(robot.end_effector)
    n = robot.model.num_positions()

    def Calc(q):
        positions = np.zeros(plant.num_positions())
        positions[order] = q
        plant.SetPositions(context, positions)
        p = frame.CalcPoseInWorld(context).translation()
        Jv = plant.CalcJacobianTranslationalVelocity(
            context, JacobianWrtVariable.kQDot, frame, np.zeros(3), plant.world_frame(),
            plant.world_frame())
        J = Jv[:, order]  # columns in the model's q order
        arm = np.arange(robot.model.base.num_chain_positions(), robot.model.chain.num_joints())
        assert J.shape[1] == n
        return p, J[:, arm]

    return Calc


@pytest.mark.parametrize("score", ["manipulability", "margin"])
def test_the_placement_reaches_every_target_within_limits_and_clear_of_the_table(
        tiago, placements, score):
    placement = placements[score]
    reach = placement.reach
    Q = reach.Q
    assert Q.shape == (3, tiago.model.num_positions())
    # One base pose for the three configurations.
    assert np.array_equal(Q[:, :3], np.tile(Q[0, :3], (3, 1)))
    fk = _DrakeKinematics(tiago)
    lower, upper = tiago.position_limits()
    check = DistanceQuery(tiago, TABLE, influence_distance=2.0)  # convex hulls: its own plant
    for q, target in zip(Q, TARGETS):
        p, Jp = fk(q)
        # The goal rows are kept to SNOPT's feasibility (1e-6; measured violations < 2e-8).
        assert np.linalg.norm(p - target) <= 1e-6, (p, target)
        assert np.all(q >= lower) and np.all(q <= upper)
        # The planner keeps d_min between spheres covering the shapes; the hulls they cover are
        # no closer (measured 0.12 m against d_min 0.05 m, both measures).
        d = check.Calc(q, np.zeros_like(q)).distance.min()
        assert d >= D_MIN - 1e-6, d
        # The reported manipulability is √det(J_p J_pᵀ) of Drake's Jacobian.
        w = math.sqrt(np.linalg.det(Jp @ Jp.T))
        assert abs(w - ArmManipulability(tiago, q)) <= 1e-9 * w
    assert reach.min_distance >= D_MIN - 1e-6
    # The base stands in front of the table, not under it (its front edge at x = 1.05 m).
    assert reach.base[0] < 1.05 - 0.2


@pytest.mark.parametrize("score", ["manipulability", "margin"])
def test_the_placement_beats_the_best_grid_cell(tiago, placements, score):
    placement = placements[score]
    grid = placement.grid
    best = placement.grid_best_index
    assert grid["score_kind"] == score and grid["cells"] == XS.size * YS.size
    assert grid["feasible"][best] and placement.grid_best == np.nanmax(grid["score"])
    # The grid's score is the measure at its own configurations, recomputed here.
    Q = grid["Q"][best]
    if score == "manipulability":
        values = [ArmManipulability(tiago, q) for q in Q]
    else:
        lower, upper = tiago.position_limits()
        arm = np.arange(3, 11)  # the torso and the arm's joints: each has two limits
        frac = (Q[:, arm] - lower[arm]) / (upper[arm] - lower[arm])
        values = np.min(np.minimum(frac, 1 - frac), axis=1)
    assert placement.grid_best == pytest.approx(min(values), rel=1e-12, abs=1e-15)
    # The optimum's score, recomputed from its configurations, beats it. Measured:
    # manipulability 0.2312 against the grid's 0.1909; margin 0.390 against 0.0 (the grid's
    # least squares clip at the limits).
    if score == "manipulability":
        optimum = min(ArmManipulability(tiago, q) for q in placement.reach.Q)
        assert optimum > 1.1 * placement.grid_best
    else:
        optimum = float(np.min(RelativeJointMargin(tiago, placement.reach.Q)))
        assert optimum > placement.grid_best + 0.1
    assert optimum == pytest.approx(placement.score, rel=1e-12)
    # And no cell of the grid does better.
    assert np.nanmax(grid["score"]) < optimum


def test_a_large_grid_is_one_batched_call(tiago):
    """≥ 2 000 cells × one target in one PlacementGrid call; every reached cell checked on a
    sample against Drake's FK; the same grid in chunks gives the same numbers."""
    target = TARGETS[1]
    xs, ys = np.linspace(-0.2, 1.2, 45), np.linspace(-0.9, 0.9, 45)
    grid = PlacementGrid(tiago, target, xs, ys)
    cells = grid["cells"]
    assert cells == 2025
    print(f"\nPlacementGrid: {cells} cells in {grid['seconds']:.2f} s "
          f"({cells / grid['seconds']:.0f} cells/s, {grid['batch_calls']} batched calls)")
    reached = grid["reached"][..., 0]
    assert 0 < reached.sum() < cells
    fk = _DrakeKinematics(tiago)
    rng = np.random.default_rng(3)
    for index in rng.choice(cells, 40, replace=False):
        cell = np.unravel_index(index, reached.shape)
        p, _ = fk(grid["Q"][cell][0])
        assert (np.linalg.norm(p - target) <= 1e-4) == reached[cell]
        assert abs(np.linalg.norm(p - target) - grid["error"][cell][0]) <= 1e-12
    # Chunks (of 20 configurations: 6 2/3 cells of 3 targets) change nothing: each
    # configuration's iteration is its own.
    small = PlacementGrid(tiago, TARGETS, xs[::11], ys[::11])
    chunked = PlacementGrid(tiago, TARGETS, xs[::11], ys[::11], chunk=20)
    for key in ("Q", "error", "reached", "manipulability", "margin", "score"):
        assert np.array_equal(small[key], chunked[key], equal_nan=True), key
    assert chunked["batch_calls"] > small["batch_calls"]


def test_the_base_placement_map_is_the_grid_of_one_target(tiago):
    target = np.array([1.0, 0.0, 0.8])
    xs, ys = np.linspace(0.0, 1.0, 5), np.linspace(-0.5, 0.5, 4)
    one = BasePlacementMap(tiago, target, xs, ys)
    grid = PlacementGrid(tiago, [target], xs, ys)
    assert np.array_equal(one["Q"], grid["Q"][:, :, 0])
    assert np.array_equal(one["reached"], grid["reached"][..., 0])
    assert np.array_equal(one["manipulability"], grid["manipulability"][..., 0],
                          equal_nan=True)


# ---- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize("targets, match", [
    ([1.0, 0.0], r"targets must be K x 3 finite positions \[m\] \(K >= 1\); got shape \(2,\)"),
    ([[1.0, 0.0], [0.5, 0.5]], r"targets must be K x 3 .* got shape \(2, 2\)"),
    ([], r"targets must be K x 3 .* got shape \(0,\)"),
    ([[1.0, 0.0, float("nan")]], r"targets must be finite; rows \[0\]"),
    ([[1.0, 0.0, 0.8], [1.0, float("inf"), 0.8]], r"targets must be finite; rows \[1\]"),
    ("table", "targets must be K x 3 finite positions"),
])
def test_targets_of_the_wrong_shape_or_not_finite_are_refused(tiago, targets, match):
    with pytest.raises(ValueError, match=match):
        PlacementGrid(tiago, targets, XS, YS)
    with pytest.raises(ValueError, match=match):
        PlaceBase(tiago, targets, XS, YS)
    with pytest.raises(ValueError, match=match):
        PositionGoals(tiago.model, targets)


def test_empty_or_bad_grids_and_options_are_refused(tiago):
    with pytest.raises(ValueError, match="xs must be a non-empty vector"):
        PlacementGrid(tiago, TARGETS, [], YS)
    with pytest.raises(ValueError, match="ys must be finite"):
        PlacementGrid(tiago, TARGETS, XS, [0.0, float("nan")])
    with pytest.raises(ValueError, match="score must be one of"):
        PlacementGrid(tiago, TARGETS, XS, YS, score="reach")
    with pytest.raises(ValueError, match="chunk must be an integer >= 1"):
        PlacementGrid(tiago, TARGETS, XS, YS, chunk=0)
    with pytest.raises(ValueError, match="iterations must be an integer >= 1"):
        PlacementGrid(tiago, TARGETS, XS, YS, iterations=0)
    with pytest.raises(ValueError, match="heading must be finite"):
        PlacementGrid(tiago, TARGETS, XS, YS, heading=float("nan"))
    with pytest.raises(ValueError, match="starts must be an integer >= 1"):
        PlaceBase(tiago, TARGETS, XS, YS, starts=0)
    with pytest.raises(ValueError, match="objective must be one of"):
        Reach(tiago, PositionGoals(tiago.model, TARGETS), np.zeros(11), objective="w")
    with pytest.raises(ValueError, match=r"q_seed must be 11 finite numbers or one such row"):
        Reach(tiago, PositionGoals(tiago.model, TARGETS), np.zeros((2, 11)))


def test_unreachable_targets_are_reported_not_reached_or_refused(tiago):
    """A target 2.5 m up: no cell reaches it (reported, the score NaN), PlaceBase says so, and
    Reach says what it tried."""
    high = [[1.25, 0.0, 2.5]]
    grid = PlacementGrid(tiago, high, XS, YS, iterations=50)
    assert not grid["reached"].any() and np.all(np.isnan(grid["score"]))
    assert np.all(grid["error"] > 0.5)
    with pytest.raises(ValueError, match=r"no cell of the 10 x 9 grid reaches every target "
                                         r"\[\[1.25, 0.0, 2.5\]\]"):
        PlaceBase(tiago, high, XS, YS, iterations=50)
    with pytest.raises(PlanningError, match=r"Reach: no configuration reaches the 1 target\(s\)"
                                            r".*tried SNOPT"):
        Reach(tiago, PositionGoals(tiago.model, high), np.array(
            [0.5, 0.0, 0.0, 0.2, 1.5, 0.0, -1.5, 1.5, 0.0, 0.0, 0.0]), solver="snopt",
            max_iterations=50)
    # Reachable one by one but not all from one cell clear of the table: said so.
    with pytest.raises(ValueError, match="reach every target but come closer than"):
        PlaceBase(tiago, [[1.3, 0.0, 0.74]], XS, YS, scene=TABLE, iterations=50)
