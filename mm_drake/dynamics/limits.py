"""Actuator limits: how much effort each actuator can give and how fast it can go.

For each actuator j of a model (an entry of τ and of η): ``|τ_j| <= effort[j]`` (N or N m) and
``|η_j| <= velocity[j]`` (m/s or rad/s); ``inf`` where there is no limit. A robot reads them from
its description (``Robot.ActuatorLimits()``: each actuated joint's URDF ``<limit effort
velocity>``, e.g. a wheel-level base's wheel motors and the arm's joints); the controller can
respect them (:mod:`mm_drake.control.limits`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import numpy.typing as npt

__all__ = ["ActuatorLimits"]


@dataclass(frozen=True)
class ActuatorLimits:
    """Per-actuator limits, in the order of τ (and η).

    Attributes:
        names: the actuators' names (the model's η names).
        effort: the largest |τ_j| (inf: none).
        velocity: the largest |η_j| (inf: none).
    """

    names: tuple
    effort: tuple
    velocity: tuple

    def __post_init__(self):
        names = tuple(self.names)
        object.__setattr__(self, "names", names)
        for field in ("effort", "velocity"):
            values = tuple(float(v) for v in np.asarray(getattr(self, field), dtype=float))
            if len(values) != len(names):
                raise ValueError(f"ActuatorLimits: {field} has {len(values)} entries for the "
                                 f"{len(names)} actuators {list(names)}")
            bad = [n for n, v in zip(names, values) if not (v > 0.0) or math.isnan(v)]
            if bad:
                raise ValueError(f"ActuatorLimits: every {field} limit must be > 0 (inf for "
                                 f"none); {bad} have {[values[names.index(b)] for b in bad]}")
            object.__setattr__(self, field, values)

    def __len__(self):
        return len(self.names)

    @property
    def any(self) -> bool:
        """Whether any limit is finite."""
        return any(math.isfinite(v) for v in self.effort + self.velocity)

    def Key(self) -> tuple:
        """Hashable: what generated code depends on."""
        return (self.names, self.effort, self.velocity)

    @property
    def code_structure(self) -> tuple:
        """What generated code is keyed by (``mm_drake.codegen.CodeStructure``): the limits
        are constants of the code."""
        return self.Key()

    def WithScale(self, effort: float = 1.0, velocity: float = 1.0) -> ActuatorLimits:
        """These limits with every effort limit times ``effort`` and every velocity limit times
        ``velocity`` (e.g. a weaker motor)."""
        return ActuatorLimits(self.names, tuple(v * effort for v in self.effort),
                              tuple(v * velocity for v in self.velocity))

    def Violations(self, tau: npt.ArrayLike, eta: npt.ArrayLike, tol: float = 1e-9) -> dict:
        """The largest excess over each limit along logged arrays ``tau`` and ``eta`` (N, m):
        ``{"effort": [...], "velocity": [...]}``, 0 where within (``tol`` relative)."""
        tau = np.atleast_2d(np.asarray(tau, dtype=float))
        eta = np.atleast_2d(np.asarray(eta, dtype=float))
        effort = np.array(self.effort)
        velocity = np.array(self.velocity)
        over_tau = np.max(np.abs(tau), axis=0) - effort * (1 + tol)
        over_eta = np.max(np.abs(eta), axis=0) - velocity * (1 + tol)
        return {"effort": np.maximum(over_tau, 0.0).tolist(),
                "velocity": np.maximum(over_eta, 0.0).tolist()}

    def AsDict(self) -> dict:
        return {name: {"effort": e, "velocity": v}
                for name, e, v in zip(self.names, self.effort, self.velocity)}
