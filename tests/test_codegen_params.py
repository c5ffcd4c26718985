"""Generated code keyed by what it is generated from; the control law's gains as run-time
parameters (one generated, compiled function serves every gain set).

What is checked:

- every structural option of the law (null-space mode, which terms are present, the zero
  pattern of the gains, limit bands, weights, the singularity damping on or off) gives another
  structure and another source hash (``code_key``); changing a gain gives neither, and traces
  nothing;
- a campaign of random continuous gain sets traces (and compiles) each function once per
  structure, and every gain set's outputs equal the generic implementation's on floats bit for
  bit, for the compiled function and for the generated Python;
- the parameter vector holds the law's own numbers (named entries against the options), and
  eq. 10's identity and the null-space terms hold with the public gains, independently of the
  parameter layout (numpy's pseudo-inverse);
- the QP's data and the closed loop's logged signals share one function across gain sets and
  equal the generic code.
"""

import numpy as np
import pytest

from mm_drake import PioneerCyton5Dof
from mm_drake.codegen import (
    CACHE_DIR_VARIABLE,
    CodeStructure,
    Generated,
    GenerationCounts,
    Rebind,
    UseCompiledCode,
)
from mm_drake.control.qp_terms import QpLayout, QpNumbers, QpProblem, QpProblemFunction
from mm_drake.control.task_space import LawStructure, SingularityDamping, TaskSpaceLaw
from mm_drake.kinematics.scalar import FLOAT
from mm_drake.systems.controller import (
    LawErrors,
    TaskErrorsFunction,
    TaskSpaceControl,
    TaskSpaceControlFunction,
    TaskSpaceController,
)

INF = float("inf")
# Joint limits for the Pioneer's arm (its URDF gives none): the "joint_limits" structures.
LIMITS = ([-INF, -INF, -INF, -1.2, -1.5], [INF, INF, INF, 1.2, 1.5])

#: One law per structural option (each differs from the default in one option).
STRUCTURES = {
    "default": {},
    "damping": {"null_space": "damping"},
    "none": {"null_space": "none"},
    "joint_limits": {"null_space": "joint_limits", "position_limits": LIMITS},
    "joint_limits_no_log": {"null_space": "joint_limits", "position_limits": LIMITS,
                            "log_manipulability_gain": 0.0},
    "joint_limits_no_push": {"null_space": "joint_limits", "position_limits": LIMITS,
                             "limit_gain": 0.0},
    "joint_limits_one_band": {"null_space": "joint_limits",
                              "position_limits": ([-INF] * 4 + [-1.5], [INF] * 4 + [1.5])},
    "undamped_inverse": {"damping": SingularityDamping(0.0, 0.0)},
    "no_gradient": {"manipulability_gain": 0.0},
    "no_null_space_damping": {"null_space_damping": 0.0},
    "full_Kp": {"Kp": [[4.0, 0.5, 0.0], [0.5, 4.0, 0.0], [0.0, 0.0, 4.0]]},
    "full_Kd": {"Kd": [[4.0, 0.0, 0.3], [0.0, 4.0, 0.0], [0.3, 0.0, 4.0]]},
    "weighted": {"actuator_weights": [10.0, 10.0, 1.0, 1.0]},
}

#: Laws of the default structure and of "joint_limits" with other numbers only.
GAIN_CHANGES = {
    "default": [{"Kp": 7.0, "Kd": 3.0}, {"Kp": [3.0, 4.0, 5.0]}, {"null_space_damping": 1.3},
                {"manipulability_gain": 5.0}, {"damping": SingularityDamping(0.05, 0.02)}],
    "joint_limits": [{"limit_gain": 30.0}, {"limit_margin": 0.2},
                     {"log_manipulability_gain": 0.7},
                     {"position_limits": ([-INF] * 3 + [-1.0, -2.0], [INF] * 3 + [1.4, 1.0])}],
}


def _Law(model, Kp=4.0, Kd=4.0, **options):
    return TaskSpaceLaw(model, Kp, Kd, **options)


def _States(rng, count):
    """Random (q, eta, r_d, rdot_d, rddot_d) of the Pioneer, away from nothing in particular
    (θ4 over a full turn: singular and damped configurations included)."""
    for _ in range(count):
        yield (rng.uniform(-2.0, 2.0, 5).tolist(), rng.uniform(-1.0, 1.0, 4).tolist(),
               *(rng.uniform(-1.0, 1.0, 3).tolist() for _ in range(3)))


def _SameCode(fn, other):
    """Whether two generated functions run the same code: the same Python code object and,
    compiled, the same C module (each module has its own function type)."""
    python, other_python = getattr(fn, "python", fn), getattr(other, "python", other)
    return python.__code__ is other_python.__code__ and type(fn) is type(other)


def _AssertSameBits(got, want):
    assert len(got) == len(want)
    for x, y in zip(got, want):
        np.testing.assert_array_equal(np.asarray(x, dtype=float), np.asarray(y, dtype=float))


@pytest.fixture(scope="module")
def pioneer():
    """A Pioneer of its own (its memo of generated functions is this module's)."""
    robot = PioneerCyton5Dof()
    return robot, robot.MakeDynamics()


def test_every_structural_option_gives_another_key_and_a_gain_none(pioneer):
    robot, dynamics = pioneer
    model = robot.model
    with UseCompiledCode("off"):  # the keys are the sources' hashes: no C needed here
        structures, keys = {}, {}
        for name, options in STRUCTURES.items():
            law = _Law(model, **options)
            structures[name] = law.code_structure
            keys[name] = TaskSpaceControlFunction(law, dynamics).code_key
        assert len(set(structures.values())) == len(STRUCTURES), structures
        # Every structure its own source, except the manipulability mode without its gradient,
        # which computes what "damping" computes: the same source, so one code object (code
        # is keyed by its source, not by the options that led to it).
        assert keys["no_gradient"] == keys["damping"]
        del keys["no_gradient"]
        assert len(set(keys.values())) == len(keys), keys
        assert all(isinstance(s, LawStructure) for s in structures.values())
        for name, changes in GAIN_CHANGES.items():
            base = _Law(model, **STRUCTURES[name])
            first = TaskSpaceControlFunction(base, dynamics)
            before = GenerationCounts()
            for change in changes:
                law = _Law(model, **{**STRUCTURES[name], **change})
                assert law.code_structure == base.code_structure, change
                assert law.parameters != base.parameters, change
                fn = TaskSpaceControlFunction(law, dynamics)
                assert _SameCode(fn, first) and fn.code_key == keys[name]
                assert fn.__globals__["law_params"] == law.parameters
            assert GenerationCounts() == before  # nothing traced, compiled or loaded
    # The structure is of the law's own model: another robot's law is another structure.
    other = PioneerCyton5Dof().model
    assert _Law(other).code_structure != _Law(model).code_structure
    assert CodeStructure(None) is None and CodeStructure((1, "a")) == (1, "a")
    with pytest.raises(TypeError, match="cannot be keyed by a object"):
        CodeStructure(object())


def test_a_traced_law_holds_only_its_structure_and_numbers(pioneer):
    """The law the generated code is traced from has no options of its own to fold in: its
    numbers come from the parameter vector (the function's bound vector, which Rebind checks)."""
    robot, dynamics = pioneer
    law = _Law(robot.model, **STRUCTURES["joint_limits"])
    traced = law.WithParameters(law.parameters)
    assert set(vars(traced)) == {"model", "structure", "_values"}
    for name in ("Kp", "Kd", "damping", "limit_gain", "null_space_damping", "position_limits"):
        assert not hasattr(traced, name), name
    with pytest.raises(ValueError, match="has 16 parameters; got 3"):
        law.WithParameters([1.0, 2.0, 3.0])
    assert law.code_structure.NumParameters() == len(law.parameters) == 16
    fn = TaskSpaceControlFunction(law, dynamics)
    assert fn.bound_vectors == {"law_params": 16}
    with pytest.raises(ValueError, match=r"bound to the vectors \{'law_params': 16\}; got "
                                         r"'law_params' of 3 values"):
        Rebind(fn, {"law_params": (1.0, 2.0, 3.0)})
    with pytest.raises(ValueError, match="got 'gains' of 16 values"):
        Rebind(fn, {"gains": law.parameters})


def test_an_implementation_closing_over_numbers_is_refused(pioneer):
    """What an implementation reads must be in the key or in a parameter vector: a number it
    closes over would be folded into code shared by every value of it."""
    robot, _ = pioneer
    gain = 3.0

    def Implementation(tape, x):
        return [gain * x[0]]

    with pytest.raises(ValueError, match=r"reads 'gain' \(a float\), which generated code is "
                                         "not keyed by"):
        Generated(robot.model, "scaled", Implementation, {"x": 1})


def test_the_parameter_vector_holds_the_laws_numbers(pioneer):
    """The named entries against the law's options; then, with the public gains and numpy
    alone: eq. 10's B a = h + K_d ė + K_p e where B has full rank (B B⁺ = I), and each
    null-space gain acting through (I − B⁺ B), which checks that the numbers reach their
    terms (the parameter layout read back, not only written)."""
    robot, _ = pioneer
    model = robot.model
    weights = [10.0, 10.0, 1.0, 2.0]
    Kp = [[4.0, 0.5, 0.0], [0.5, 5.0, 0.0], [0.0, 0.0, 6.0]]
    options = dict(Kp=Kp, Kd=[3.0, 2.0, 1.5], null_space="joint_limits",
                   position_limits=LIMITS, limit_margin=0.15, limit_gain=40.0,
                   log_manipulability_gain=0.8, null_space_damping=1.7,
                   actuator_weights=weights, damping=SingularityDamping(0.02, 0.04))
    law = _Law(model, **options)
    named = dict(zip(law.ParameterNames(), law.parameters))
    assert len(named) == len(law.parameters)
    for (i, j), value in np.ndenumerate(np.array(Kp)):
        assert named.get(f"Kp[{i},{j}]", 0.0) == value
    assert [named[f"Kd[{i},{i}]"] for i in range(3)] == [3.0, 2.0, 1.5]
    assert (named["damping_threshold"], named["max_damping"]) == (0.02, 0.04)
    assert (named["null_space_damping"], named["limit_gain"],
            named["log_manipulability_gain"]) == (1.7, 40.0, 0.8)
    for name, low, high in (("theta4", -1.2, 1.2), ("theta5", -1.5, 1.5)):
        width = 0.15 * (high - low)
        assert named[f"band_low[{name}]"] == low + width
        assert named[f"band_high[{name}]"] == high - width
    assert [named[f"inverse_weight[{a}]"] for a in model.actuator_velocity_names()] == [
        1.0 / w for w in weights]

    rng = np.random.default_rng(3)
    W_inv = np.diag(1.0 / np.array(weights))
    checked = 0
    for q, eta, r_d, rdot_d, rddot_d in _States(rng, 40):
        q[3] = rng.uniform(-1.15, 1.15)  # in and out of θ4's band [-0.84, 0.84]
        a, e, ed, w, lam2 = law.Acceleration(q, eta, r_d, rdot_d, rddot_d, FLOAT)
        if w < 0.05:  # the damping (w_0 = 0.02) and near-singular B: not this check's
            continue
        checked += 1
        _, _, h, _, (_, B, _) = model.TaskErrorTerms(q, eta, r_d, rdot_d, rddot_d, FLOAT)
        B = np.array(B)
        # Eq. 10 with the public gains: B a = h + K_d ė + K_p e (tolerance: round-off of a
        # 3 × 3 solve with cond(B W⁻¹ Bᵀ) below ~1e4 here; measured < 1e-12).
        rhs = np.array(h) + law.Kd @ np.array(ed) + law.Kp @ np.array(e)
        np.testing.assert_allclose(B @ np.array(a), rhs, rtol=1e-9, atol=1e-9)
        # k_null and k_l act through the weighted projector N = I − B⁺ B, B⁺ = W⁻¹ Bᵀ (B W⁻¹
        # Bᵀ)⁻¹: a(k + δ) − a(k) = N (−δ η) and N (−δ Sᵀ d), d the depth in the bands.
        N = np.eye(4) - W_inv @ B.T @ np.linalg.solve(B @ W_inv @ B.T, B)
        S = np.array(model.SRows(q, FLOAT))
        depth = np.zeros(5)
        for i, (low, high) in ((3, (-1.2, 1.2)), (4, (-1.5, 1.5))):
            band_low, band_high = low + 0.15 * (high - low), high - 0.15 * (high - low)
            depth[i] = max(q[i] - band_high, 0.0) + min(q[i] - band_low, 0.0)
        for change, term in (({"null_space_damping": 1.7 + 0.5}, -0.5 * np.array(eta)),
                             ({"limit_gain": 40.0 + 10.0}, -10.0 * S.T @ depth)):
            other = _Law(model, **{**options, **change})
            assert other.code_structure == law.code_structure
            a2 = other.Acceleration(q, eta, r_d, rdot_d, rddot_d, FLOAT)[0]
            # Same tolerance as above: the difference of two such solutions.
            np.testing.assert_allclose(np.array(a2) - np.array(a), N @ term, rtol=1e-8,
                                       atol=1e-9)
    assert checked >= 20


@pytest.fixture(scope="module")
def campaign_robot():
    """Another Pioneer of its own: the campaign test counts what its functions generate."""
    robot = PioneerCyton5Dof()
    return robot, robot.MakeDynamics()


def _RandomOptions(rng, structure):
    options = {"null_space_damping": rng.uniform(0.5, 4.0),
               "damping": SingularityDamping(rng.uniform(0.01, 0.05), rng.uniform(0.01, 0.05))}
    if structure == "joint_limits":
        lower = [-INF] * 3 + list(rng.uniform(-2.0, -1.0, 2))
        upper = [INF] * 3 + list(rng.uniform(1.0, 2.0, 2))
        options.update(null_space="joint_limits", position_limits=(lower, upper),
                       limit_gain=rng.uniform(10.0, 200.0), limit_margin=rng.uniform(0.05, 0.3),
                       log_manipulability_gain=rng.uniform(0.5, 4.0))
    else:
        options.update(manipulability_gain=rng.uniform(1.0, 40.0))
    return rng.uniform(1.0, 20.0, 3), rng.uniform(1.0, 10.0, 3), options


def test_a_campaign_of_random_gains_generates_once_per_structure(campaign_robot, monkeypatch,
                                                                  tmp_path):
    """N random continuous gain sets on two structures: the controllers' control and error
    functions are traced once per structure (and compiled once per new source, with an empty
    disk cache), every controller of a structure runs the same function, and each gain set's
    outputs equal the generic implementation's bit for bit (compiled and Python)."""
    robot, dynamics = campaign_robot
    monkeypatch.setenv(CACHE_DIR_VARIABLE, str(tmp_path / "cache"))
    rng = np.random.default_rng(2024)
    structures = ("manipulability", "joint_limits")
    count = 12
    before = GenerationCounts()

    def Controller(structure):
        Kp, Kd, options = _RandomOptions(rng, structure)
        return TaskSpaceController(robot, Kp, Kd, dynamics=dynamics, **options)

    controllers = {s: [Controller(s) for _ in range(count)] for s in structures}
    generated = {k: v - before[k] for k, v in GenerationCounts().items()}
    # Two functions per structure (the control law and the error outputs), traced once each.
    assert generated["traces"] == 2 * len(structures), generated
    # Each compiled once: built (the disk cache is empty) or, when an earlier test of this
    # process compiled the same source, its module shared; none loaded from disk.
    compiled = hasattr(controllers[structures[0]][0].ControlFunction(), "c_source")
    assert generated["c_loads"] == 0, generated
    assert generated["c_builds"] + generated["c_shared"] == (
        generated["traces"] if compiled else 0), generated
    assert generated["sources"] <= generated["traces"]
    for s, group in controllers.items():
        first = group[0].ControlFunction()
        assert all(_SameCode(c.ControlFunction(), first) for c in group), s
        assert len({c.law.parameters for c in group}) == count  # every gain set its own
    for group in controllers.values():
        for c in group:
            fn, errors = c.ControlFunction(), TaskErrorsFunction(c.law)
            ws = dynamics.CreateWorkspace()
            for q, eta, r_d, rdot_d, rddot_d in _States(rng, 4):
                want = TaskSpaceControl(c.law, dynamics, ws, q, eta, r_d, rdot_d, rddot_d, FLOAT)
                _AssertSameBits(fn(ws, q, eta, r_d, rdot_d, rddot_d), want)
                if compiled:
                    assert fn is not fn.python
                    _AssertSameBits(fn.python(ws, q, eta, r_d, rdot_d, rddot_d), want)
                want_errors = LawErrors(c.law, q, eta, r_d, rdot_d, FLOAT)[:3]
                _AssertSameBits(errors(q, eta, r_d, rdot_d), want_errors)
            if compiled:
                assert fn.fallbacks == 0


def test_the_qp_data_serves_every_gain_set(pioneer):
    """QpProblemFunction: one function for three sets of the law's gains and the QP's numbers
    (weights, limits, barrier gains; both bound vectors, at run time), equal to the generic
    QpProblem bit for bit."""
    robot, dynamics = pioneer
    model = robot.model
    layout = QpLayout(4, 5, 3, model.num_constraints(), effort_index=(0, 1, 2, 3),
                      compensated=(), speed_index=(0, 1, 2, 3), joint_index=(3,),
                      friction=True, distances=True)
    rng = np.random.default_rng(8)
    laws = [_Law(model, Kp=rng.uniform(1.0, 20.0, 3), Kd=rng.uniform(1.0, 10.0, 3),
                 null_space_damping=rng.uniform(0.5, 3.0)) for _ in range(3)]

    def Numbers():
        return QpNumbers(layout, layout.Params(
            posture_weight=rng.uniform(1e-4, 1e-2), task_weight=rng.uniform(0.5, 2.0, 3),
            effort=rng.uniform(10.0, 30.0, 4), speed=rng.uniform(1.0, 2.0, 4),
            speed_horizon=rng.uniform(0.05, 0.2), k1=rng.uniform(1.0, 3.0),
            k2=rng.uniform(2.0, 4.0), lower=[-rng.uniform(1.0, 1.5)],
            upper=[rng.uniform(1.0, 1.5)]))

    first = QpProblemFunction(laws[0], dynamics, layout, Numbers())
    before = GenerationCounts()
    cases = [(law, Numbers()) for law in laws]
    fns = [QpProblemFunction(law, dynamics, layout, numbers) for law, numbers in cases]
    assert GenerationCounts() == before and all(_SameCode(fn, first) for fn in fns)
    ws = dynamics.CreateWorkspace()
    for (law, numbers), fn in zip(cases, fns):
        for q, eta, r_d, rdot_d, rddot_d in _States(rng, 3):
            want = QpProblem(law, dynamics, layout, ws, q, eta, r_d, rdot_d, rddot_d, numbers,
                             FLOAT)
            _AssertSameBits(fn(ws, q, eta, r_d, rdot_d, rddot_d), want)


def test_closed_loops_of_new_gains_generate_nothing_and_log_the_generic_tau(pioneer):
    """Three closed loops with new continuous gains after a first: nothing traced or compiled
    (control, errors, the logged signals), and the logged τ (the generated signals function)
    equals the generic law at every logged sample, bit for bit."""
    from mm_drake import BuildClosedLoop, Circle, Simulate

    robot, dynamics = pioneer
    trajectory = Circle(center=(0.0, 0.0), radius=1.0, period=20.0)
    q0 = [0.9, -0.4, 1.45, 0.25, -0.25]

    def Run(omega, k_null):
        loop = BuildClosedLoop(robot, trajectory, omega * omega, 2.0 * omega,
                               plant_dynamics=dynamics, controller_dynamics=dynamics,
                               null_space_damping=k_null, log_period=0.1)
        return loop, Simulate(loop, 0.5, q0=q0)

    Run(2.0, 2.0)
    before = GenerationCounts()
    rng = np.random.default_rng(4)
    runs = [Run(rng.uniform(1.0, 4.0), rng.uniform(0.5, 3.0)) for _ in range(3)]
    assert GenerationCounts() == before
    ws = dynamics.CreateWorkspace()
    for loop, result in runs:
        law = loop.controller.law
        for k in range(len(result.times)):
            want = TaskSpaceControl(law, dynamics, ws, result.q[k].tolist(),
                                    result.eta[k].tolist(), result.r_d[k].tolist(),
                                    result.rdot_d[k].tolist(), result.rddot_d[k].tolist(),
                                    FLOAT)[0]
            np.testing.assert_array_equal(result.tau[k], np.asarray(want, dtype=float))
