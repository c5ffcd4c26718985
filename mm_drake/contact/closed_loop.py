"""The contact twin in closed loop: the twin's plant, the map to the model's state, the same
``TaskSpaceController`` and desired posture as the ideal closed loop, and its simulation.

.. code-block:: text

    DesiredPostureSource ──desired──▶ TaskSpaceController ──tau──▶ twin MultibodyPlant
                                             ▲                           │ state
                                             └─ FreeBaseToModelState ◀───┘

The plant is discrete (SAP), so the controller is evaluated once per plant step on the state at
its start (a zero-order hold of τ over the step), as a digital controller running at the plant's
rate would be.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from mm_drake.contact.twin import MONITOR_FIELDS, ContactTwin
from mm_drake.control.qp import DEFAULT_CONTROL_PERIOD, QpOptions
from mm_drake.control.task_space import LawOptions
from mm_drake.robots.robot import Robot
from mm_drake.systems.controller import TaskSpaceController
from mm_drake.systems.desired import DesiredPostureSource
from mm_drake.validation import FiniteVector, Positive

if TYPE_CHECKING:
    import numpy.typing as npt
    from pydrake.trajectories import Trajectory

    from mm_drake.contact.twin import ContactParameters
    from mm_drake.dynamics.reduced import ReducedDynamics

__all__ = ["BuildContactClosedLoop", "ContactClosedLoop", "ContactResult", "SimulateContact"]


@dataclass
class ContactClosedLoop:
    """Named handles of the diagram :func:`BuildContactClosedLoop` builds."""

    diagram: object
    plant: object
    scene_graph: object
    twin: ContactTwin
    controller: object
    source: object
    state_map: object
    monitor: object
    loggers: dict
    robot: Robot
    trajectory: object
    controller_dynamics: object
    log_period: float


@dataclass
class ContactResult:
    """Logs of a contact-twin run, one row per logged sample.

    ``q``, ``eta`` (N, n), (N, m): the model's state as the twin's map gives it (φ wrapped to
    (−π, π]); ``base_height`` (N,) the root link's height (its sinkage, negative);
    ``r``, ``r_d``, ``posture_error`` (N, p); ``tau`` (N, m) the controller's command;
    ``limit_scale`` (N,) or None; ``wheels`` (N, 11): per wheel the monitor's fields
    (``mm_drake.contact.twin.MONITOR_FIELDS``, left then right) and the casters' normal force;
    ``lambda_model`` (N, k): the constraint force the ideal model predicts at the twin's state
    and τ (to set against the contact's lateral and traction forces); ``plant_positions``
    (N, the twin plant's positions: its free base's quaternion and position, then its joints),
    for drawing it. ``stats``: wall time,
    real-time factor, steps, the contact parameters.
    """

    times: np.ndarray
    q: np.ndarray
    eta: np.ndarray
    base_height: np.ndarray
    r: np.ndarray
    r_d: np.ndarray
    posture_error: np.ndarray
    tau: np.ndarray
    wheels: np.ndarray
    lambda_model: np.ndarray
    limit_scale: np.ndarray | None = None
    plant_positions: np.ndarray | None = None
    stats: dict = field(default_factory=dict)
    #: The QP's records, every step (``mm_drake.systems.sampled.ReadRecords``); None for the
    #: analytic law.
    controller_records: dict | None = None
    #: With a scene: the obstacles' total force on the robot [N] (N_steps, 3), every plant
    #: step, and its sample times; None without a scene.
    obstacle_force: np.ndarray | None = None
    obstacle_force_times: np.ndarray | None = None

    def Wheel(self, side: int, name: str) -> np.ndarray:
        """One monitor field of the left (0) or right (1) wheel."""
        return self.wheels[:, side * len(MONITOR_FIELDS) + MONITOR_FIELDS.index(name)]

    @property
    def caster_normal(self) -> np.ndarray:
        return self.wheels[:, -1]


def BuildContactClosedLoop(robot: Robot, trajectory: Trajectory, Kp: npt.ArrayLike,
                           Kd: npt.ArrayLike, *, parameters: ContactParameters | None = None,
                           controller_dynamics: ReducedDynamics | None = None,
                           law_options: LawOptions | None = None, log_period: float = 0.01,
                           controller: str = "analytic", qp: QpOptions | None = None,
                           scene: object = None, **controller_options) -> ContactClosedLoop:
    """The twin of ``robot`` under the task-space controller (see the module docstring).

    Args are those of ``BuildClosedLoop`` (the controller's options: ``law_options`` and its
    fields as keywords, ``null_space``, ..., ``actuator_limits``; ``controller="qp"`` with its
    ``qp`` options and ``scene``), and
    ``parameters``: the twin's :class:`ContactParameters`. ``log_period`` [s] must be a
    multiple of the plant's step. The QP runs at the twin's step (its ``qp.period`` must be
    that step or left at its default): the discrete plant holds τ over each step, as it holds
    the analytic law's, and the scene's obstacles are real collision geometry in the twin."""
    if controller not in ("analytic", "qp"):
        raise ValueError(f"controller must be 'analytic' or 'qp'; got {controller!r}")
    if controller == "analytic" and (qp is not None or scene is not None):
        raise ValueError("qp options and a scene are for controller='qp'")
    from mm_drake.systems.closed_loop import CheckControllerOptions

    CheckControllerOptions("BuildContactClosedLoop", controller_options,
                           "qp" if controller == "qp" else None,
                           ("parameters", "controller_dynamics", "law_options", "log_period",
                            "controller", "qp", "scene"))
    twin = ContactTwin(robot, parameters) if scene is None else ContactTwin(
        robot, parameters, scene=scene)
    log_period = Positive("log_period", log_period, "s")
    step = twin.parameters.time_step
    steps = log_period / step
    if abs(steps - round(steps)) > 1e-9 * steps:
        raise ValueError(f"log_period {log_period!r} s must be a multiple of the twin's time "
                         f"step {step!r} s")
    if controller == "qp":
        if qp is None:
            qp = QpOptions(period=step)
        elif qp.period != step:
            if qp.period != DEFAULT_CONTROL_PERIOD:
                raise ValueError(f"the QP's period {qp.period!r} s must be the twin's time step "
                                 f"{step!r} s (the plant holds τ over its step)")
            qp = dataclasses.replace(qp, period=step)
    model = robot.model
    if trajectory.rows() != model.num_task_coordinates():
        raise ValueError(f"the trajectory has {trajectory.rows()} rows but the model's task "
                         f"posture has p = {model.num_task_coordinates()}")
    if controller_dynamics is None:
        controller_dynamics = robot.MakeDynamics()
    builder = DiagramBuilder()
    plant, scene_graph = twin.AddToBuilder(builder)
    state_map = builder.AddNamedSystem("state_map", twin.MakeStateMap())
    monitor = builder.AddNamedSystem("wheel_monitor", twin.MakeContactMonitor())
    controller_kind = controller
    if controller == "qp":
        from mm_drake.systems.sampled import QpTaskSpaceController

        system = QpTaskSpaceController(robot, Kp, Kd, options=qp, dynamics=controller_dynamics,
                                       law_options=law_options, scene=scene, hold=False,
                                       **controller_options)
    else:
        system = TaskSpaceController(robot, Kp, Kd, dynamics=controller_dynamics,
                                     law_options=law_options, desired_input="stacked",
                                     **controller_options)
    controller = builder.AddNamedSystem("controller", system)
    source = builder.AddNamedSystem("desired_posture", DesiredPostureSource(trajectory))
    builder.Connect(plant.get_state_output_port(), state_map.get_input_port(0))
    builder.Connect(state_map.get_output_port(0), controller.GetInputPort("plant_state"))
    builder.Connect(source.GetOutputPort("desired"), controller.GetInputPort("desired"))
    builder.Connect(controller.GetOutputPort("tau"), plant.get_actuation_input_port())
    builder.Connect(plant.get_body_poses_output_port(), monitor.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    monitor.GetInputPort("body_spatial_velocities"))
    builder.Connect(plant.get_contact_results_output_port(),
                    monitor.GetInputPort("contact_results"))
    loggers = {
        "model_state": LogVectorOutput(state_map.get_output_port(0), builder, log_period),
        "desired": LogVectorOutput(source.GetOutputPort("desired"), builder, log_period),
        "wheels": LogVectorOutput(monitor.get_output_port(0), builder, log_period),
        "plant_state": LogVectorOutput(plant.get_state_output_port(), builder, log_period),
    }
    if scene is not None:
        # The obstacles' force on the robot, every step (a contact lasts a few steps).
        loggers["obstacle_force"] = LogVectorOutput(monitor.GetOutputPort("obstacle_force"),
                                                    builder, step)
    if controller_kind == "qp":
        # Every step's record (what the QP chose and which constraints were active).
        loggers["record"] = LogVectorOutput(controller.GetOutputPort("record"), builder, step)
    diagram = builder.Build()
    diagram.set_name("contact_closed_loop")
    return ContactClosedLoop(diagram=diagram, plant=plant, scene_graph=scene_graph, twin=twin,
                             controller=controller, source=source, state_map=state_map,
                             monitor=monitor, loggers=loggers, robot=robot,
                             trajectory=trajectory, controller_dynamics=controller_dynamics,
                             log_period=log_period)


def SimulateContact(closed_loop: ContactClosedLoop, duration: float, *, q0: npt.ArrayLike,
                    eta0: npt.ArrayLike | None = None,
                    max_wall_time: float | None = None) -> ContactResult:
    """Simulates the twin's closed loop from the model's (q0, η0) (the base on the floor,
    moving as its wheels roll) for ``duration`` s; ``max_wall_time`` [s] stops a run that
    takes longer (RuntimeError)."""
    robot = closed_loop.robot
    model = robot.model
    n, m, p = model.num_positions(), model.num_actuators(), model.num_task_coordinates()
    duration = Positive("duration", duration, "s")
    q0 = FiniteVector("q0", q0, n, model.position_names())
    eta0 = np.zeros(m) if eta0 is None else FiniteVector("eta0", eta0, m,
                                                         model.actuator_velocity_names())
    simulator = Simulator(closed_loop.diagram)
    context = simulator.get_mutable_context()
    plant_context = closed_loop.plant.GetMyMutableContextFromRoot(context)
    closed_loop.twin.SetModelState(plant_context, q0, eta0)
    if max_wall_time is not None:
        limit = Positive("max_wall_time", max_wall_time, "s")
        start = [None]

        def Monitor(root_context):
            from pydrake.systems.framework import EventStatus

            if start[0] is not None and time.perf_counter() - start[0] > limit:
                return EventStatus.ReachedTermination(closed_loop.diagram, "max_wall_time")
            return EventStatus.Succeeded()

        simulator.set_monitor(Monitor)
    simulator.Initialize()
    start_wall = time.perf_counter()
    if max_wall_time is not None:
        start[0] = start_wall
    simulator.AdvanceTo(duration)
    wall = time.perf_counter() - start_wall
    if context.get_time() < duration * (1 - 1e-12):
        raise RuntimeError(f"the contact simulation stopped at t = {context.get_time():.4g} s of "
                           f"{duration:g} s: it used more than max_wall_time = {max_wall_time} s")
    logs = {key: logger.FindLog(context) for key, logger in closed_loop.loggers.items()}
    times = logs["model_state"].sample_times().copy()
    X = logs["model_state"].data().T.copy()
    desired = logs["desired"].data().T.copy()
    wheels = logs["wheels"].data().T.copy()
    plant_state = logs["plant_state"].data().T
    z_index = closed_loop.twin.root_body.floating_positions_start() + 6
    controller = closed_loop.controller
    plant_dynamics = robot.MakeDynamics()
    lam_fn = plant_dynamics.ConstraintForceFunction()
    ws_p = plant_dynamics.CreateWorkspace()
    outputs = model.PlantOutputsFunction()
    taus, errors, scales, rs, lams = [], [], [], [], []
    records = None
    if "record" in logs:
        # The QP: the τ each logged state got, from the controller's records (every step).
        from mm_drake.systems.closed_loop import HeldRecordIndex
        from mm_drake.systems.sampled import ReadRecords

        records = ReadRecords(controller.record_layout, logs["record"].data().T)
        index = HeldRecordIndex(records["t"], times, controller.period)
        taus = records["tau"][index].tolist()
        errors = records["posture_error"][index].tolist()
        for x, tau in zip(X.tolist(), taus):
            rs.append(outputs(x[:n], x[n:])[1])
            lams.append(lam_fn(ws_p, x[:n], x[n:], tau))
    else:
        control = controller.ControlFunction()
        ws = closed_loop.controller_dynamics.CreateWorkspace()
        for x, d in zip(X.tolist(), desired.tolist()):
            out = control(ws, x[:n], x[n:], d[:p], d[p:2 * p], d[2 * p:])
            taus.append(out[0])
            errors.append(out[1])
            scales.append(out[6])
            rs.append(outputs(x[:n], x[n:])[1])
            lams.append(lam_fn(ws_p, x[:n], x[n:], list(out[0])))
    stats = {
        "wall_time": wall,
        "real_time_factor": duration / wall if wall > 0 else float("inf"),
        "steps": int(round(duration / closed_loop.twin.parameters.time_step)),
        "duration": duration,
        "log_period": closed_loop.log_period,
        "mass": closed_loop.twin.mass,
        # Where the free base's quaternion (w, x, y, z) and position are in plant_positions.
        "base_positions_start": int(closed_loop.twin.root_body.floating_positions_start()),
        "point_stiffness": closed_loop.twin.stiffness,
        **{f"contact_{k}": v for k, v in closed_loop.twin.parameters.AsDict().items()},
    }
    return ContactResult(
        times=times, q=X[:, :n], eta=X[:, n:], base_height=plant_state[:, z_index].copy(),
        r=np.array(rs), r_d=desired[:, :p], posture_error=np.array(errors),
        tau=np.array(taus), wheels=wheels, lambda_model=np.array(lams),
        limit_scale=(np.array(scales) if controller.actuator_limits is not None and scales
                     else None),
        plant_positions=plant_state[:, :closed_loop.plant.num_positions()].copy(), stats=stats,
        controller_records=records,
        obstacle_force=(logs["obstacle_force"].data().T.copy() if "obstacle_force" in logs
                        else None),
        obstacle_force_times=(logs["obstacle_force"].sample_times().copy()
                              if "obstacle_force" in logs else None))
