"""The scene in the contact twin (ContactTwin(robot, parameters, scene)): a robot driven into a
wall is stopped by it, and the wall's force balances the wheels' push; a robot clear of every
obstacle moves exactly as without a scene (the robot's shapes touch neither the floor nor each
other), with no force from the obstacles."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from mm_drake.contact.twin import ContactParameters, ContactTwin
from mm_drake.robots import PioneerCyton5Dof
from mm_drake.scene import Box, RobotCollisionGeometry, Scene

TORQUE = 1.0  # [N m] on each wheel
DURATION = 1.5  # [s]


@pytest.fixture(scope="module")
def robot():
    return PioneerCyton5Dof(wheel_level=True)


def _Run(robot, scene):
    """Drives the twin straight ahead with TORQUE on both wheels for DURATION; returns (model
    state log, obstacle force log or None, twin, the final contact results' force)."""
    collision = None if scene is None else RobotCollisionGeometry(robot, visual_fallback=True)
    twin = ContactTwin(robot, ContactParameters(time_step=1e-3), scene=scene,
                       collision=collision)
    builder = DiagramBuilder()
    plant, _ = twin.AddToBuilder(builder)
    monitor = builder.AddSystem(twin.MakeContactMonitor())
    builder.Connect(plant.get_body_poses_output_port(), monitor.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    monitor.GetInputPort("body_spatial_velocities"))
    builder.Connect(plant.get_contact_results_output_port(),
                    monitor.GetInputPort("contact_results"))
    torque = builder.AddSystem(ConstantVectorSource(np.array([TORQUE, TORQUE, 0.0, 0.0])))
    builder.Connect(torque.get_output_port(), plant.get_actuation_input_port())
    state_map = builder.AddSystem(twin.MakeStateMap())
    builder.Connect(plant.get_state_output_port(), state_map.get_input_port(0))
    states = LogVectorOutput(state_map.get_output_port(0), builder, 0.01)
    forces = None
    if scene is not None:
        forces = LogVectorOutput(monitor.GetOutputPort("obstacle_force"), builder, 0.01)
    else:
        assert monitor.num_output_ports() == 1  # as before: no obstacle port
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    twin.SetModelState(plant.GetMyMutableContextFromRoot(context), np.zeros(7), np.zeros(4))
    simulator.AdvanceTo(DURATION)
    results = plant.get_contact_results_output_port().Eval(plant.GetMyContextFromRoot(context))
    return (states.FindLog(context).data(),
            None if forces is None else forces.FindLog(context).data(), twin,
            twin.ObstacleContactForce(results))


def test_a_robot_driven_into_a_wall_is_stopped_by_it(robot):
    free, _, _, _ = _Run(robot, None)
    wall = Scene((Box("wall", (0.2, 2.0, 1.0), (0.55, 0.0, 0.5)),), "wall")
    states, forces, twin, last = _Run(robot, wall)
    assert free[0, -1] > 1.5  # without the wall the base runs on
    assert states[0, -1] < 0.15  # the arm (0.33 m ahead of the axle) meets the wall's face
    # At the end the base stands still, pressed against the wall: the wall's push balances
    # the wheels' (2 τ / r along -x; frictionless caster).
    assert np.max(np.abs(states[7:9, -10:])) < 1e-2  # wheel rates [rad/s]
    push = 2 * TORQUE / robot.model.base.wheel_radius
    assert forces[0, -1] == pytest.approx(-push, rel=2e-2)
    np.testing.assert_array_equal(forces[:, -1], last)
    assert set(twin.robot_geometry_ids.values()) >= {"link4", "link5", "end_effector"}
    assert not {"left_wheel", "right_wheel"} & set(twin.robot_geometry_ids.values())


def test_a_robot_clear_of_the_obstacles_feels_nothing(robot):
    free, _, _, _ = _Run(robot, None)
    far = Scene((Box("wall", (0.2, 2.0, 1.0), (5.55, 0.0, 0.5)),
                 Box("shelf", (0.5, 0.5, 1.0), (1.0, 1.0, 0.5))), "room")
    states, forces, twin, last = _Run(robot, far)
    assert np.all(forces == 0.0) and np.all(last == 0.0)
    # The robot's shapes touch neither the floor nor each other: the run is the same, bit for
    # bit, as without a scene.
    np.testing.assert_array_equal(states, free)


def test_bad_scene_arguments(robot):
    with pytest.raises(ValueError, match="scene must be an mm_drake.scene.Scene"):
        ContactTwin(robot, scene="wall")
    with pytest.raises(ValueError, match="give a scene"):
        ContactTwin(robot, collision=RobotCollisionGeometry(robot))
    with pytest.raises(ValueError, match="RobotCollisionGeometry of this robot"):
        ContactTwin(robot, scene=Scene(()),
                    collision=RobotCollisionGeometry(PioneerCyton5Dof(wheel_level=True)))
