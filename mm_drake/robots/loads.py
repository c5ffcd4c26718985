"""The floor's normal forces on a standing base: how the robot's weight is shared among its
ground contacts, and so how much friction each driven wheel has (the QP's friction budget,
``mm_drake.control.qp.FrictionBudget``).

The ideal model has no normal forces (nothing in eq. 7 holds the base up). With the base's
ground contacts from its description (``mm_drake.robots.stance.BaseSupport``: points rigid with
the root link R, on the floor) and its centre of mass C, the static loads N_i ≥ 0 must carry the
weight W and its moment:

    Σ N_i = W,    Σ N_i x_i = W x_C,    Σ N_i y_i = W y_C        (x, y in R's floor plane).

With three contacts that fixes them; with more the base is statically indeterminate and the
share depends on the contacts' compliance. For equally stiff contacts under a rigid base (the
contact twin's default, ``ContactParameters.caster_stiffness_ratio = 1``) the deflections are a
plane, so the loads are affine in the contact positions — the minimum-norm solution of the three
equations. :func:`StaticNormalLoads` computes it and, where a load would be negative (a contact
that would lift off), drops that contact and solves again. Accelerations shift the loads (the
zero-moment point moves away from C's projection): the estimate is static, and the friction
budget's ``safety`` factor is where a user leaves room for that.

Units: N, m.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mm_drake.robots.support import GRAVITY

if TYPE_CHECKING:
    import numpy.typing as npt

    from mm_drake.dynamics.multibody import MultibodyWorkspace
    from mm_drake.robots.robot import Robot

__all__ = ["StaticNormalLoads", "WheelLoads"]


def StaticNormalLoads(points: npt.ArrayLike, p_C: npt.ArrayLike, weight: float) -> np.ndarray:
    """The static normal loads [N] (N,) of contacts at ``points`` (N × 2, in the floor's plane)
    carrying ``weight`` [N] with its centre of mass over ``p_C`` (2): the minimum-norm
    (equal-stiffness) solution, contacts that would pull dropped (see the module docstring).

    Raises:
        ValueError: fewer than three contacts, or C outside their hull (the base would tip:
            no non-negative loads exist).
    """
    P = np.asarray(points, dtype=float).reshape(-1, 2)
    c = np.asarray(p_C, dtype=float).reshape(2)
    if len(P) < 3:
        raise ValueError(f"a base needs at least 3 ground contacts to stand; got {len(P)}")
    active = np.ones(len(P), dtype=bool)
    rhs = weight * np.array([1.0, c[0], c[1]])
    while True:
        G = np.vstack([np.ones(active.sum()), P[active].T])
        loads = np.zeros(len(P))
        loads[active] = np.linalg.lstsq(G, rhs, rcond=None)[0]
        residual = float(np.max(np.abs(G @ loads[active] - rhs)))
        if residual > 1e-9 * max(weight, 1.0) * (1.0 + float(np.max(np.abs(P)))):
            raise ValueError(f"the centre of mass over {c.tolist()} is outside the support of "
                             f"the contacts {P.tolist()}: no non-negative loads carry it (the "
                             "base would tip)")
        if loads.min() >= 0.0:
            return loads
        active[int(np.argmin(loads))] = False


class WheelLoads:
    """The static normal load on each driven wheel at the controller's configuration, for the
    QP's friction budget: ``loads = WheelLoads(robot)(workspace, q)`` (one per wheel, in the
    order of the robot's ``wheel_joints``).

    The contacts come from the description (``BaseSupport``; one per link: a wheel is one
    contact patch, its cylinder's two lowest ends merged), C at q and the weight from the
    dynamics' workspace (``MultibodyDynamics.CalcCenterOfMassPositionInWorld``: the
    controller's own masses, its mass scale included).

    Raises:
        ValueError: a robot without round ground contacts in its description, or whose driven
            wheels are not among them.
    """

    def __init__(self, robot: Robot) -> None:
        from mm_drake.robots.stance import BaseSupport

        wheel_joints = tuple(getattr(robot, "wheel_joints", ()) or ())
        if len(wheel_joints) != 2:
            raise ValueError(f"the static wheel loads need a differential drive's two wheel "
                             f"joints; {robot.name!r} names {list(wheel_joints)}")
        support = BaseSupport(robot)
        if support is None:
            raise ValueError(f"{robot.name!r} has no round collision geometry rigid with its "
                             "base to stand on; give FrictionBudget(normal_load=...)")
        description = robot.Description()
        wheel_links = [description.joints[j].child for j in wheel_joints]
        # One contact per link (a wheel's cylinder gives both ends of its lowest line: one
        # contact patch, one spring, at their middle).
        links = list(dict.fromkeys(c[0] for c in support.contacts))
        self._points = np.array([np.mean([[c[1], c[2]] for c in support.contacts
                                          if c[0] == link], axis=0) for link in links])
        self._wheel = np.array([wheel_links.index(link) if link in wheel_links else -1
                                for link in links])
        self.contact_links = tuple(links)
        missing = [link for k, link in enumerate(wheel_links) if not np.any(self._wheel == k)]
        if missing:
            raise ValueError(f"the driven wheels {missing} are not among {robot.name!r}'s ground "
                             f"contacts {list(support.contact_links)}")
        plant = robot.MakeMultibodyDynamics().plant
        self._weight = GRAVITY * float(plant.CalcTotalMass(plant.CreateDefaultContext()))
        self._pose = list(robot.model.base.pose_indices())
        self.contacts = support.contacts

    def Loads(self, p_RC: npt.ArrayLike, weight: float | None = None) -> np.ndarray:
        """Each driven wheel's load [N] with the centre of mass over ``p_RC`` (in the root
        link's floor plane)."""
        loads = StaticNormalLoads(self._points, np.asarray(p_RC)[:2],
                                  self._weight if weight is None else weight)
        return np.array([loads[self._wheel == k].sum() for k in range(2)])

    def __call__(self, workspace: MultibodyWorkspace, q: npt.ArrayLike) -> np.ndarray:
        dynamics = workspace.dynamics
        # Sets q in the workspace's context (the generated step does not write it).
        p_WC = dynamics.CalcCenterOfMassPositionInWorld(q, workspace=workspace)
        weight = GRAVITY * dynamics.plant.CalcTotalMass(workspace.context)
        x, y, phi = (q[i] for i in self._pose)
        c, s = np.cos(phi), np.sin(phi)
        dx, dy = p_WC[0] - x, p_WC[1] - y
        return self.Loads((c * dx + s * dy, -s * dx + c * dy), weight)
