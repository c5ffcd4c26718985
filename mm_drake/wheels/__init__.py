"""Wheels as the real actuators: the wheel-level differential drive (:mod:`.base`); wheels split
out of a lumped base body are a description's (:mod:`mm_drake.description.wheels`). Actuator
limits are in :mod:`mm_drake.dynamics.limits` (what they are) and :mod:`mm_drake.control.limits`
(how the controller respects them)."""
