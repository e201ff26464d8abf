"""The torques of a run in safe mode (after a fall or a fault, see :mod:`wbosc.behaviors.runtime.safety`).

* ``damping``: ``τ_i = −DAMPING · τmax_i · q̇_i``, clipped to the effort limits: every joint
  brakes in proportion to its strength, the robot settles without a kick;
* ``zero``: no torque at all (the robot goes limp).
"""

from __future__ import annotations

import numpy as np

#: Joint damping of the safe mode, per unit of effort limit (s/rad): τ_i = −DAMPING τmax_i q̇_i.
DAMPING = 0.1
SAFE_MODES = ("damping", "zero")


def safe_torques(joint_velocities: np.ndarray, effort_limits: np.ndarray, mode: str) -> np.ndarray:
    """Torques of a safe mode: ``damping`` brakes every joint (clipped to its effort limit),
    ``zero`` sends none."""
    if mode not in SAFE_MODES:
        raise ValueError(f"unknown safe mode {mode!r}; modes: {', '.join(SAFE_MODES)}")
    if mode == "zero":
        return np.zeros_like(effort_limits)
    return np.clip(-DAMPING * effort_limits * joint_velocities, -effort_limits, effort_limits)
