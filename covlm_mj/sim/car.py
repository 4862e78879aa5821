"""The ego car: a four-wheeled MuJoCo vehicle with suspension, built with ``mujoco.MjSpec``.

Body tree (``name`` = ``"ego"``; x forward, y left, z up; origin on the ground at the footprint centre)::

    ego              free joint ego_root; chassis + cabin boxes; explicit mass, low centre of mass
      ego_wheel_fl/fr  slide ego_susp_f? (z, spring-damper), hinges ego_steer_f? (z) and ego_roll_f? (y)
      ego_wheel_rl/rr  slide ego_susp_r? (z, spring-damper), hinge ego_roll_r? (y)

Actuators, added contiguously in this order: ``ego_motor_rl/rr`` (rear-wheel drive; torque
``throttle * (2 T - 2 T w / w_max)`` clipped to ``+-T``: constant up to ``w_max / 2``, then fading to zero),
``ego_brake_fl/fr/rl/rr`` (viscous actuator, torque ``-ctrl * k * w`` clipped; :meth:`Car.apply_control`
sets ``ctrl`` from the wheel speed so that the torque is the pedal's share of the maximum, whatever the
speed), ``ego_steer_fl/fr`` (position servos; Ackermann angles are computed in :meth:`Car.apply_control`).

The brake pedal is progressive: torque share ``k1 p + (1 - k1) p^3`` with ``k1`` = full throttle force /
full brake force (0.32), so that near zero a unit of brake slows the car as much as a unit of throttle
speeds it up (3 m/s^2 per unit) and the full pedal still brakes at ~9.5 m/s^2. A purely viscous brake
(torque ``brake * k * w``) reached full torque at 16 % pedal at 20 km/h: 20x the throttle's slope, so
zero-mean action noise braked on average (results/README.md §4.6).

Collision bitmasks: wheel spheres contype=1 conaffinity=0 (touch the ground only; group 3; ``priority=1``
so the tyre friction/solref of :class:`CarConfig` win over the ground's); chassis box contype=2
conaffinity=1 (touches the ground, and obstacles/NPCs with contype=0 conaffinity=2; group 3). Visual
boxes/cylinders have contype=conaffinity=0 (group 1). Every geom carries ``userdata = [SemanticClass.EGO]``.

Physics options (:func:`configure_physics`): timestep 0.01 s, ``implicitfast`` integrator (velocity-dependent
motor/brake gains, servo and suspension damping are integrated implicitly), pyramidal cone, Newton solver
with ``iterations=20`` and ``ls_iterations=8``. Stable at 0.005 s too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from covlm_mj.semantics import SemanticClass

WHEELS = ("fl", "fr", "rl", "rr")
_EGO = [float(SemanticClass.EGO)]
_VISUAL_GROUP = 1
_COLLISION_GROUP = 3
_GRAVITY = 9.81


@dataclass(frozen=True)
class CarConfig:
    """Geometry (m), masses (kg), actuation (N m, rad/s), suspension and tyre parameters of the car."""

    length: float = 4.5
    width: float = 1.8
    body_height: float = 0.75  # lower body box
    ground_clearance: float = 0.18
    cabin_length: float = 2.4
    cabin_width: float = 1.6
    cabin_height: float = 0.5
    wheelbase: float = 2.7
    track: float = 1.55
    wheel_radius: float = 0.33
    wheel_width: float = 0.22
    chassis_mass: float = 1320.0
    wheel_mass: float = 20.0
    com_x: float = 0.1  # centre of mass ahead of the footprint centre
    com_height: float = 0.42  # above the ground
    max_steer_deg: float = 35.0  # mean (bicycle-model) front steer angle at steer = +-1
    steer_kp: float = 1500.0  # N m/rad, critically damped servo
    max_motor_torque: float = 700.0  # per rear wheel
    max_wheel_speed: float = 60.0  # rad/s where the motor torque reaches zero (~71 km/h)
    max_brake_torque: float = 1100.0  # per wheel
    brake_gain: float = (
        400.0  # N m s/rad: the brake's viscous slope near standstill (full torque above ~3 km/h)
    )
    wheel_damping: float = 0.5  # rolling resistance, N m s/rad
    suspension_stiffness: float = 30000.0  # N/m per wheel (~1.5 Hz sprung-mass frequency)
    suspension_damping: float = 2500.0  # N s/m per wheel
    suspension_travel: float = 0.1  # bump/droop stop either way
    friction: float = 1.0  # tyre sliding friction
    tire_timeconst: float = 0.05  # wheel-ground contact solref time constant, s (>= 4 timesteps)
    rest_sink: float = 0.007  # static wheel-ground penetration with these defaults; set_pose starts there

    @property
    def total_mass(self) -> float:
        """Chassis plus wheels, kg."""
        return self.chassis_mass + 4 * self.wheel_mass

    @property
    def top_speed(self) -> float:
        """Theoretical top speed in m/s (where the motor torque reaches zero)."""
        return self.max_wheel_speed * self.wheel_radius

    @property
    def full_brake_decel(self) -> float:
        """m/s^2 of the full brake pedal on level ground above ~3 km/h: all four wheels' maximum torque."""
        return 4.0 * self.max_brake_torque / (self.wheel_radius * self.total_mass)

    def brake_share(self, pedal: float | np.ndarray) -> float | np.ndarray:
        """The share of the maximum brake torque at a brake pedal in [0, 1] (progressive, see the module)."""
        k1 = min(2.0 * self.max_motor_torque / (4.0 * self.max_brake_torque), 1.0)
        return k1 * pedal + (1.0 - k1) * pedal**3

    def pedal_for_decel(self, decel: float | np.ndarray) -> np.ndarray:
        """The brake pedal in [0, 1] that slows the car by `decel` m/s^2 (1 beyond the full pedal's): the
        inverse of `brake_share` times `full_brake_decel`, read off a fine table (the share is monotone)."""
        pedals = np.linspace(0.0, 1.0, 1001)
        return np.interp(decel, self.brake_share(pedals) * self.full_brake_decel, pedals)


def configure_physics(spec: mujoco.MjSpec, timestep: float = 0.01) -> None:
    """Sets the solver options the car is tuned for on `spec` (see the module docstring)."""
    opt = spec.option
    opt.timestep = timestep
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.iterations = 20
    opt.ls_iterations = 8


def add_car(spec: mujoco.MjSpec, cfg: CarConfig = CarConfig(), name: str = "ego") -> None:
    """Adds the car body tree (free joint), its actuators and sensors (if any) to `spec`."""
    if spec.nuser_geom < 1:
        spec.nuser_geom = 1
    box, sphere, cyl = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_CYLINDER
    hinge, slide = mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE
    limited = mujoco.mjtLimited.mjLIMITED_TRUE
    visual = dict(contype=0, conaffinity=0, group=_VISUAL_GROUP, userdata=_EGO)

    chassis = spec.worldbody.add_body(name=name)
    chassis.add_freejoint(name=f"{name}_root")
    _set_inertia(chassis, cfg.chassis_mass, [cfg.com_x, 0.0, cfg.com_height])
    lx, ly, lz = cfg.length, cfg.width, cfg.body_height + cfg.cabin_height
    m12 = cfg.chassis_mass / 12.0
    chassis.inertia = [m12 * (ly**2 + lz**2), m12 * (lx**2 + lz**2), m12 * (lx**2 + ly**2)]
    body_size = [cfg.length / 2, cfg.width / 2, cfg.body_height / 2]
    body_pos = [0.0, 0.0, cfg.ground_clearance + cfg.body_height / 2]
    chassis.add_geom(
        name=f"{name}_chassis_col",
        type=box,
        size=body_size,
        pos=body_pos,
        contype=2,
        conaffinity=1,
        group=_COLLISION_GROUP,
        friction=[0.5, 0.005, 0.0001],
        userdata=_EGO,
        rgba=[1, 0, 0, 0.3],
    )
    chassis.add_geom(
        name=f"{name}_body_vis", type=box, size=body_size, pos=body_pos, rgba=[0.8, 0.1, 0.1, 1], **visual
    )
    chassis.add_geom(
        name=f"{name}_cabin_vis",
        type=box,
        size=[cfg.cabin_length / 2, cfg.cabin_width / 2, cfg.cabin_height / 2],
        pos=[-0.2, 0.0, cfg.ground_clearance + cfg.body_height + cfg.cabin_height / 2],
        rgba=[0.3, 0.3, 0.4, 1],
        **visual,
    )

    r, w, mw = cfg.wheel_radius, cfg.wheel_width, cfg.wheel_mass
    steer_range = 1.5 * math.radians(cfg.max_steer_deg)
    steer_jnt_range = math.degrees(steer_range) if spec.compiler.degree else steer_range  # compiler unit
    a, t = cfg.wheelbase / 2, cfg.track / 2
    for wname, (x, y) in zip(WHEELS, [(a, t), (a, -t), (-a, t), (-a, -t)], strict=True):
        front = wname.startswith("f")
        wheel = chassis.add_body(name=f"{name}_wheel_{wname}", pos=[x, y, r])
        _set_inertia(wheel, mw, [0.0, 0.0, 0.0])
        wheel.inertia = [mw * (3 * r**2 + w**2) / 12, 0.5 * mw * r**2, mw * (3 * r**2 + w**2) / 12]
        # Spring preloaded with the static corner load, so that the rest position is q = 0.
        share = 0.5 + (cfg.com_x / cfg.wheelbase if front else -cfg.com_x / cfg.wheelbase)
        preload = 0.5 * share * cfg.chassis_mass * _GRAVITY
        wheel.add_joint(
            name=f"{name}_susp_{wname}",
            type=slide,
            axis=[0, 0, 1],
            stiffness=cfg.suspension_stiffness,
            springref=-preload / cfg.suspension_stiffness,
            damping=cfg.suspension_damping,
            range=[-cfg.suspension_travel, cfg.suspension_travel],
            limited=limited,
            armature=1.0,
        )
        if front:
            wheel.add_joint(
                name=f"{name}_steer_{wname}",
                type=hinge,
                axis=[0, 0, 1],
                range=[-steer_jnt_range, steer_jnt_range],
                limited=limited,
                armature=0.2,
                damping=5.0,
            )
        wheel.add_joint(
            name=f"{name}_roll_{wname}", type=hinge, axis=[0, 1, 0], damping=cfg.wheel_damping, armature=0.05
        )
        wheel.add_geom(
            name=f"{name}_wheel_{wname}_col",
            type=sphere,
            size=[r, 0, 0],
            contype=1,
            conaffinity=0,
            condim=3,
            priority=1,
            friction=[cfg.friction, 0.005, 0.0001],
            solref=[cfg.tire_timeconst, 1.0],
            group=_COLLISION_GROUP,
            userdata=_EGO,
            rgba=[0, 0, 1, 0.3],
        )
        wheel.add_geom(
            name=f"{name}_wheel_{wname}_vis",
            type=cyl,
            size=[r, w / 2, 0],
            quat=[math.sqrt(0.5), math.sqrt(0.5), 0, 0],
            rgba=[0.1, 0.1, 0.1, 1],
            **visual,
        )
        spec.add_exclude(bodyname1=name, bodyname2=f"{name}_wheel_{wname}")  # even without filterparent

    tm = cfg.max_motor_torque
    for wname in ("rl", "rr"):
        _affine_actuator(
            spec, f"{name}_motor_{wname}", f"{name}_roll_{wname}", 2 * tm, -2 * tm / cfg.max_wheel_speed, tm
        )
    for wname in WHEELS:
        _affine_actuator(
            spec, f"{name}_brake_{wname}", f"{name}_roll_{wname}", 0.0, -cfg.brake_gain, cfg.max_brake_torque
        )
    for wname in ("fl", "fr"):
        act = spec.add_actuator(
            name=f"{name}_steer_{wname}", target=f"{name}_steer_{wname}", trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        act.set_to_position(kp=cfg.steer_kp, dampratio=1.0)
        act.ctrllimited = limited
        act.ctrlrange = [-steer_range, steer_range]


def _set_inertia(body: mujoco.MjsBody, mass: float, ipos: list[float]) -> None:
    body.explicitinertial = True
    body.mass = mass
    body.ipos = ipos  # must be explicit: MjSpec does not default it to the body origin
    body.iquat = [1.0, 0.0, 0.0, 0.0]


def _affine_actuator(
    spec: mujoco.MjSpec, name: str, joint: str, g0: float, g_vel: float, tmax: float
) -> None:
    """Joint actuator, torque ``ctrl * (g0 + g_vel * joint velocity)`` clipped to +-tmax, ctrl in [0, 1]."""
    act = spec.add_actuator(name=name, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.gaintype = mujoco.mjtGain.mjGAIN_AFFINE
    act.gainprm[:3] = [g0, 0.0, g_vel]
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.ctrlrange = [0.0, 1.0]
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.forcerange = [-tmax, tmax]


class Car:
    """Binds a compiled model to the car named `name`: indices of its joints/actuators/geoms, and helpers.

    `cfg` must be the config the car was built with. The per-step helpers do no allocation beyond floats.
    """

    def __init__(self, model: mujoco.MjModel, cfg: CarConfig = CarConfig(), name: str = "ego"):
        def find(kind: mujoco.mjtObj, n: str) -> int:
            i = mujoco.mj_name2id(model, kind, n)
            if i < 0:
                raise KeyError(f"{kind.name} {n!r} not in model")
            return i

        def joints(prefix: str, wheels: tuple[str, ...]) -> list[int]:
            return [find(mujoco.mjtObj.mjOBJ_JOINT, f"{name}_{prefix}_{w}") for w in wheels]

        self.cfg, self.name = cfg, name
        self.body_id = find(mujoco.mjtObj.mjOBJ_BODY, name)
        root = find(mujoco.mjtObj.mjOBJ_JOINT, f"{name}_root")
        self.qpos_adr = int(model.jnt_qposadr[root])
        self.dof_adr = int(model.jnt_dofadr[root])
        steer, roll, susp = joints("steer", ("fl", "fr")), joints("roll", WHEELS), joints("susp", WHEELS)
        self.steer_qpos = model.jnt_qposadr[steer].astype(np.intp)
        self.steer_dof = model.jnt_dofadr[steer].astype(np.intp)
        self.roll_dof = model.jnt_dofadr[roll].astype(np.intp)
        self.susp_qpos = model.jnt_qposadr[susp].astype(np.intp)
        self.susp_dof = model.jnt_dofadr[susp].astype(np.intp)

        acts = ["motor_rl", "motor_rr"] + [f"brake_{w}" for w in WHEELS] + ["steer_fl", "steer_fr"]
        self.actuator_ids = np.array(
            [find(mujoco.mjtObj.mjOBJ_ACTUATOR, f"{name}_{n}") for n in acts], np.intp
        )
        a0, n = int(self.actuator_ids[0]), len(acts)
        contiguous = np.array_equal(self.actuator_ids, np.arange(a0, a0 + n))
        self._act_idx: slice | np.ndarray = slice(a0, a0 + n) if contiguous else self.actuator_ids
        self._ctrl = np.zeros(n)

        wheels = [find(mujoco.mjtObj.mjOBJ_BODY, f"{name}_wheel_{w}") for w in WHEELS]
        self.geom_ids = np.flatnonzero(np.isin(model.geom_bodyid, [self.body_id, *wheels])).astype(np.intp)
        on_chassis = model.geom_bodyid[self.geom_ids] == self.body_id
        colliding = model.geom_contype[self.geom_ids] != 0
        self.chassis_geom_ids = self.geom_ids[on_chassis & colliding]
        self.wheel_geom_ids = self.geom_ids[~on_chassis & colliding]

        self._min_brake_w = cfg.max_brake_torque / cfg.brake_gain  # below it the brake is viscous
        self._max_steer = math.radians(cfg.max_steer_deg)
        self._half_track_over_l = 0.5 * cfg.track / cfg.wheelbase
        self._inv_r = 1.0 / cfg.wheel_radius

    def set_pose(self, data: mujoco.MjData, x: float, y: float, yaw: float, speed: float = 0.0) -> None:
        """Puts the car at rest height at (x, y, yaw), moving forward at `speed` m/s with wheels straight.

        Wheels spin at speed / radius; controls are zeroed. Call ``mj_forward`` afterwards.
        """
        a, d = self.qpos_adr, self.dof_adr
        h = 0.5 * yaw
        data.qpos[a : a + 7] = (x, y, -self.cfg.rest_sink, math.cos(h), 0.0, 0.0, math.sin(h))
        data.qvel[d : d + 6] = (speed * math.cos(yaw), speed * math.sin(yaw), 0.0, 0.0, 0.0, 0.0)
        data.qpos[self.steer_qpos] = 0.0
        data.qvel[self.steer_dof] = 0.0
        data.qpos[self.susp_qpos] = 0.0
        data.qvel[self.susp_dof] = 0.0
        data.qvel[self.roll_dof] = speed * self._inv_r
        self._ctrl[:] = 0.0
        data.ctrl[self._act_idx] = self._ctrl

    def apply_control(self, data: mujoco.MjData, throttle: float, steer: float) -> None:
        """Writes data.ctrl: throttle > 0 drives, < 0 brakes; steer +1 = full left (inputs in [-1, 1])."""
        c = self._ctrl
        drive, pedal = (throttle, 0.0) if throttle >= 0.0 else (0.0, -throttle)
        c[0] = c[1] = drive
        if pedal > 0.0:  # viscous gain for the wanted torque at each wheel's current speed
            w = np.maximum(np.abs(data.qvel[self.roll_dof]), self._min_brake_w)
            c[2:6] = np.minimum(self.cfg.brake_share(pedal) * self._min_brake_w / w, 1.0)
        else:
            c[2:6] = 0.0
        # Ackermann: both wheels aim at the same turn centre on the rear axle line.
        t = math.tan(steer * self._max_steer)
        k = self._half_track_over_l * t
        c[6] = math.atan(t / (1.0 - k))  # left wheel (inner when turning left)
        c[7] = math.atan(t / (1.0 + k))
        data.ctrl[self._act_idx] = c

    def pose(self, data: mujoco.MjData) -> tuple[float, float, float]:
        """x, y, yaw (rad) of the car frame."""
        a = self.qpos_adr
        x, y, _, qw, qx, qy, qz = data.qpos[a : a + 7].tolist()
        return x, y, math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))

    def speed(self, data: mujoco.MjData) -> float:
        """Signed forward speed in m/s (body-frame x velocity)."""
        a, d = self.qpos_adr, self.dof_adr
        qw, qx, qy, qz = data.qpos[a + 3 : a + 7].tolist()
        vx, vy, vz = data.qvel[d : d + 3].tolist()  # free joint: world-frame linear velocity
        return (
            vx * (1.0 - 2.0 * (qy * qy + qz * qz))
            + vy * 2.0 * (qx * qy + qw * qz)
            + vz * 2.0 * (qx * qz - qw * qy)
        )

    def up_z(self, data: mujoco.MjData) -> float:
        """World z component of the chassis z axis: 1 upright, cos(tilt) in general, < 0 flipped."""
        a = self.qpos_adr
        qx, qy = data.qpos[a + 4 : a + 6].tolist()
        return 1.0 - 2.0 * (qx * qx + qy * qy)

    def steering_angle(self, data: mujoco.MjData) -> float:
        """Mean front-wheel steer angle in rad (positive = left)."""
        q = data.qpos
        return 0.5 * (float(q[self.steer_qpos[0]]) + float(q[self.steer_qpos[1]]))
