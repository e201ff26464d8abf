"""The simulated world made to differ from the controller's model: masses, a payload, friction.

The controller's Pinocchio model is built from the robot description; the MuJoCo plant from the
same URDF, so by default the two agree (to about 1e-13). A robustness sweep changes the plant
only, after it is built, so the controller works with a model that is wrong in a known way:

* ``mass_error`` e: the model's masses are (1 + e) times the plant's, i.e. every robot body of the
  plant has its mass and rotational inertia divided by (1 + e) (e = 0.1: the model believes the
  robot 10 % heavier than it is);
* a payload: ``mass`` kg more on one link, spread like the link's own mass (its mass and inertia
  scaled; its centre of mass stays);
* ``friction``: the sliding friction coefficient of every contact (robot, floor, scene objects),
  where the controller's friction cones keep the robot description's coefficient.

Only the simulated plant (:class:`~wbosc.controller.mujoco_plant.MujocoPlant`) can be varied so;
the changes last for the plant's life (``reset`` keeps them).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from wbosc.controller.mujoco_plant import MujocoPlant
from wbosc.controller.plant import Plant


@dataclass(frozen=True)
class SimulatedVariation:
    """How the simulated plant differs from the controller's model (defaults: not at all)."""

    mass_error: float = 0.0
    payload_body: str | None = None
    payload_mass: float = 0.0
    friction: float | None = None

    def __post_init__(self) -> None:
        if not self.mass_error > -1.0:
            raise ValueError(f"mass_error must be > -1 (the model's masses are (1 + e) times the plant's), "
                             f"got {self.mass_error!r}")
        if not self.payload_mass >= 0.0:
            raise ValueError(f"payload mass must be >= 0 kg, got {self.payload_mass!r}")
        if self.friction is not None and not self.friction > 0.0:
            raise ValueError(f"friction must be > 0, got {self.friction!r}")

    @property
    def changes_anything(self) -> bool:
        return bool(self.mass_error or self.payload_mass or self.friction is not None)


def vary_simulated_plant(plant: Plant, variation: SimulatedVariation) -> None:
    """Apply ``variation`` to the simulated ``plant`` in place (TypeError for another plant)."""
    if not variation.changes_anything:
        return
    if not isinstance(plant, MujocoPlant):
        raise TypeError(f"only the simulated plant can have its masses or friction varied, not {type(plant).__name__}")
    model = plant.model
    root = plant.link_body(plant.robot.root_body)[0]
    robot_bodies = np.flatnonzero(model.body_rootid == root)
    if variation.mass_error:
        model.body_mass[robot_bodies] /= 1.0 + variation.mass_error
        model.body_inertia[robot_bodies] /= 1.0 + variation.mass_error
    if variation.payload_mass:
        if variation.payload_body is None:
            raise ValueError("a payload needs the link that carries it")
        body = plant.link_body(variation.payload_body)[0]
        scale = 1.0 + variation.payload_mass / model.body_mass[body]
        model.body_mass[body] *= scale
        model.body_inertia[body] *= scale
    if variation.friction is not None:
        model.geom_friction[:, 0] = variation.friction
    mujoco.mj_setConst(model, plant.data)  # derived constants (subtree masses, ...) from the new values
    plant.reset()
