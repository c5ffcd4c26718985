"""LawOptions: the task-space law's options declared once, for the law, the controller systems,
the closed loop and the scenario."""

from dataclasses import replace

import numpy as np
import pytest

from mm_drake.control.task_space import LawOptions, SingularityDamping, TaskSpaceLaw
from mm_drake.robots import PioneerCyton5Dof, Tiago
from mm_drake.scenarios.scenario import CONTROLLER_OPTIONS, Scenario, ScenarioFromDict
from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE
from mm_drake.systems.controller import MakeTaskSpaceLaw, TaskSpaceController


@pytest.fixture(scope="module")
def robot():
    return PioneerCyton5Dof()


def test_options_and_keywords_make_the_same_law(robot):
    options = LawOptions(null_space="damping", null_space_damping=3.0,
                         damping=SingularityDamping(0.05, 0.02), base_weight=4.0)
    by_options = MakeTaskSpaceLaw(robot, 4.0, 4.0, options)
    by_keywords = MakeTaskSpaceLaw(robot, 4.0, 4.0, null_space="damping",
                                   null_space_damping=3.0,
                                   damping=SingularityDamping(0.05, 0.02), base_weight=4.0)
    assert by_options.Key() == by_keywords.Key()
    assert by_options.options == by_keywords.options == options
    # base_weight k: the base's actuators (v, φ̇) weigh k, the arm's 1.
    assert by_options.actuator_weights == (4.0, 4.0, 1.0, 1.0)
    # keywords replace fields of the options given
    changed = MakeTaskSpaceLaw(robot, 4.0, 4.0, options, null_space_damping=1.0)
    assert changed.null_space_damping == 1.0 and changed.damping == options.damping


def test_a_controller_keeps_its_options_through_scalar_conversion(robot):
    options = LawOptions(null_space="none", damping={"threshold": 0.04, "max_damping": 0.01})
    controller = TaskSpaceController(robot, 4.0, 4.0, law_options=options)
    assert controller.law.options == options
    autodiff = controller.ToAutoDiffXd()
    assert autodiff.law.options == options
    assert autodiff.law.Key() == controller.law.Key()


def test_the_options_are_plain_frozen_data():
    options = LawOptions(null_space="joint_limits", limit_gain=30.0,
                         position_limits=(np.array([-1.0, -2.0]), [1.0, 2.0]),
                         actuator_weights=np.array([1.0, 2.0]))
    assert options.position_limits == ((-1.0, -2.0), (1.0, 2.0))
    assert options.actuator_weights == (1.0, 2.0)
    assert hash(options) == hash(LawOptions.FromDict(options.AsDict()))
    assert LawOptions.FromDict(options.AsDict()) == options
    assert options.AsDict()["damping"] == {"threshold": 0.03, "max_damping": 0.03}
    with pytest.raises(AttributeError):
        options.limit_gain = 1.0


@pytest.mark.parametrize("changes, message", [
    ({"null_spcae": "damping"}, r"unknown argument 'null_spcae' \(did you mean 'null_space'"),
    ({"null_space": "limits"}, "null_space must be one of"),
    ({"limit_margin": 0.5}, r"limit_margin β must be in \(0, 0.5\)"),
    ({"limit_gain": -1.0}, "limit_gain k_l"),
    ({"damping": {"treshold": 0.1}}, "did you mean 'threshold'"),
    ({"damping": 0.1}, "damping must be a SingularityDamping"),
    ({"actuator_weights": "heavy"}, "actuator_weights must be one positive number per"),
    ({"base_weight": 2.0, "actuator_weights": (1.0, 1.0)}, "base_weight or actuator_weights"),
    ({"base_weight": 0.0}, "base_weight"),
])
def test_bad_options_are_refused_by_name(changes, message):
    with pytest.raises(ValueError, match=message):
        LawOptions(**changes)


def test_the_laws_model_checks_stay_the_laws(robot):
    model = robot.model
    with pytest.raises(ValueError, match="actuator_weights must be 4 positive finite numbers"):
        TaskSpaceLaw(model, 4.0, 4.0, actuator_weights=(1.0, 2.0))
    with pytest.raises(ValueError, match="needs position_limits"):
        TaskSpaceLaw(model, 4.0, 4.0, null_space="joint_limits")
    with pytest.raises(ValueError, match="law_options must be a LawOptions"):
        TaskSpaceLaw(model, 4.0, 4.0, {"null_space": "none"})


def test_a_scenario_describes_the_law_by_the_same_options():
    assert set(CONTROLLER_OPTIONS) | {"null_space", "null_space_damping",
                                      "manipulability_gain"} == set(LawOptions.Names())
    scenario = ScenarioFromDict({
        "robot": "tiago", "null_space": "joint_limits",
        "controller_options": {"limit_gain": 50.0, "damping": {"threshold": 0.05,
                                                               "max_damping": 0.02}}})
    options = scenario.LawOptions()
    assert options == LawOptions(null_space="joint_limits", limit_gain=50.0,
                                 damping=SingularityDamping(0.05, 0.02))
    # a bad value is refused when the scenario is made, naming the scenario and the option
    with pytest.raises(ValueError, match=r"Scenario: limit_margin β must be in \(0, 0.5\)"):
        Scenario(robot="tiago", null_space="joint_limits",
                 controller_options={"limit_margin": 0.7})
    # the closed loop's controller runs exactly these options (the robot's joint limits filled)
    loop = replace(TIAGO_EXAMPLE, duration=0.1,
                   controller_options={"limit_gain": 50.0}).Build(Tiago())
    law = loop.controller.law
    assert law.limit_gain == 50.0 and law.null_space == "joint_limits"
    assert law.options.position_limits is not None
