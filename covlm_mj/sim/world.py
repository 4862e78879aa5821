"""The simulated world: a town's static scene plus the ego car, compiled once, stepped at the control rate."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from covlm_mj.semantics import SemanticClass
from covlm_mj.sim.car import Car, CarConfig, add_car, configure_physics
from covlm_mj.towns.registry import Town
from covlm_mj.towns.scene import SceneConfig, build_scene

#: Adds bodies (NPC vehicles, pedestrians, props) to the spec before it is compiled.
SpecExtension = Callable[[mujoco.MjSpec], None]


@dataclass(frozen=True)
class PhysicsConfig:
    """Physics timestep and control rate; the world takes round(1 / (control_hz * timestep)) substeps."""

    timestep: float = 0.01
    control_hz: float = 10.0

    def __post_init__(self) -> None:
        if not 0.0 < self.timestep <= 0.02:
            raise ValueError(f"physics timestep must be in (0, 0.02] s, got {self.timestep}")
        if not 0.0 < self.control_hz <= 1.0 / self.timestep:
            raise ValueError(
                f"control_hz must be in (0, 1/timestep={1 / self.timestep:g}], got {self.control_hz}"
            )

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return max(round(1.0 / (self.control_hz * self.timestep)), 1)

    @property
    def control_dt(self) -> float:
        """Simulated seconds per control step."""
        return self.substeps * self.timestep


@dataclass(frozen=True)
class WorldConfig:
    """Everything the compiled MuJoCo model depends on."""

    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    car: CarConfig = field(default_factory=CarConfig)
    scene: SceneConfig = field(default_factory=SceneConfig)


class World:
    """A town scene with the ego car: owns the MuJoCo model and data and advances them one control step."""

    def __init__(
        self, town: Town, cfg: WorldConfig = WorldConfig(), extensions: Sequence[SpecExtension] = ()
    ):
        self.town = town
        self.cfg = cfg
        spec = build_scene(town, cfg.scene)
        add_car(spec, cfg.car)
        for extend in extensions:
            extend(spec)
        configure_physics(spec, cfg.physics.timestep)
        self.spec = spec
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.car = Car(self.model, cfg.car)
        self.geom_class = self.model.geom_user[:, 0].astype(np.int8) if self.model.nuser_geom else None
        self._chassis = np.zeros(self.model.ngeom, dtype=bool)
        self._chassis[self.car.chassis_geom_ids] = True
        self.substeps = cfg.physics.substeps
        self.dt = cfg.physics.control_dt

    def reset(self, x: float, y: float, yaw: float, speed: float = 0.0) -> None:
        """Reset the simulation and place the ego at (x, y, yaw) moving forward at `speed` m/s."""
        mujoco.mj_resetData(self.model, self.data)
        self.car.set_pose(self.data, x, y, yaw, speed)
        mujoco.mj_forward(self.model, self.data)

    def step(self, throttle: float, steer: float) -> None:
        """Apply the (already clipped) control and advance one control step."""
        self.apply_control(throttle, steer)
        self.advance()

    def apply_control(self, throttle: float, steer: float) -> None:
        """Write the (already clipped) control for the next control step."""
        self.car.apply_control(self.data, throttle, steer)

    def advance(self) -> None:
        """One control step of physics (`substeps` calls of mj_step; a PhysicsBatch does this for many)."""
        mujoco.mj_step(self.model, self.data, nstep=self.substeps)

    def ego_collision(self) -> SemanticClass | None:
        """The class of what the ego chassis touches now (the ground too: a flipped car), or None."""
        contact = self.ego_contact()
        return None if contact is None else contact[0]

    def ego_contact(self) -> tuple[SemanticClass, np.ndarray] | None:
        """The ego chassis's first contact now: the class it touches and the contact point (world x, y, z),
        or None."""
        n = self.data.ncon
        if n == 0:
            return None
        geom = self.data.contact.geom[:n]
        hits = self._chassis[geom]
        mask = hits[:, 0] | hits[:, 1]
        if not mask.any():
            return None
        k = int(np.flatnonzero(mask)[0])
        other = geom[k, 1] if hits[k, 0] else geom[k, 0]
        kind = (
            SemanticClass(int(self.geom_class[other])) if self.geom_class is not None else SemanticClass.NONE
        )
        return kind, self.data.contact.pos[k].copy()
