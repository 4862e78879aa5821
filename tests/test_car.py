"""The ego car on a flat ground: acceleration, braking, tracking, stability, settling, determinism."""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np
import pytest

from covlm_mj.semantics import SemanticClass
from covlm_mj.sim.car import Car, CarConfig, add_car, configure_physics

KMH = 1.0 / 3.6
NSTEP = 10  # physics steps per 10 Hz control step at dt = 0.01


def build(dt: float = 0.01, cfg: CarConfig | None = None) -> tuple[mujoco.MjModel, mujoco.MjData, Car]:
    cfg = cfg or CarConfig()
    spec = mujoco.MjSpec()
    spec.nuser_geom = 1
    configure_physics(spec, timestep=dt)
    spec.worldbody.add_geom(
        name="ground", type=mujoco.mjtGeom.mjGEOM_BOX, size=[1000, 1000, 1], pos=[0, 0, -1],
        contype=1, conaffinity=1, friction=[1.0, 0.005, 0.0001],
    )  # fmt: skip
    add_car(spec, cfg)
    model = spec.compile()
    return model, mujoco.MjData(model), Car(model, cfg)


@pytest.fixture(scope="module")
def sim() -> tuple[mujoco.MjModel, mujoco.MjData, Car]:
    return build()


def reset(model: mujoco.MjModel, data: mujoco.MjData, car: Car, speed: float = 0.0, yaw: float = 0.0) -> None:
    mujoco.mj_resetData(model, data)
    car.set_pose(data, 0.0, 0.0, yaw, speed)
    mujoco.mj_forward(model, data)


def drive(model, data, car, controller, seconds: float, nstep: int = NSTEP, on_step=None) -> None:
    """Runs `controller(t) -> (throttle, steer)` at the control rate for `seconds`."""
    dt_ctrl = model.opt.timestep * nstep
    for k in range(round(seconds / dt_ctrl)):
        car.apply_control(data, *controller(k * dt_ctrl))
        mujoco.mj_step(model, data, nstep=nstep)
        if on_step is not None:
            on_step(k)


def speed_p(car: Car, data, v_ref: float, gain: float = 1.0) -> float:
    return float(np.clip(gain * (v_ref - car.speed(data)), -1.0, 1.0))


def test_structure(sim):
    model, _, car = sim
    assert 1400 <= model.body_subtreemass[car.body_id] <= 1500
    assert np.all(model.geom_user[car.geom_ids, 0] == SemanticClass.EGO)
    assert len(car.chassis_geom_ids) >= 1
    assert np.all(model.geom_contype[car.chassis_geom_ids] == 2)
    assert np.all(model.geom_conaffinity[car.chassis_geom_ids] == 1)
    wheels = model.geom_type[car.geom_ids] == mujoco.mjtGeom.mjGEOM_SPHERE
    assert wheels.sum() == 4
    assert np.all(model.geom_contype[car.geom_ids[wheels]] == 1)
    assert np.all(model.geom_conaffinity[car.geom_ids[wheels]] == 0)
    visual = car.geom_ids[model.geom_contype[car.geom_ids] == 0]
    assert np.all(model.geom_conaffinity[visual] == 0) and np.all(model.geom_group[visual] <= 2)


def test_acceleration_and_top_speed(sim):
    model, data, car = sim
    reset(model, data, car)
    speeds: list[float] = []
    drive(model, data, car, lambda t: (1.0, 0.0), 12.0, on_step=lambda k: speeds.append(car.speed(data)))
    v = np.array(speeds)
    t25 = (np.argmax(v >= 25 * KMH) + 1) * 0.1
    print(f"0-25 km/h: {t25:.2f} s, speed after 12 s: {v[-1] / KMH:.1f} km/h")
    assert v.max() >= 25 * KMH and t25 <= 5.0
    assert v.max() >= 50 * KMH
    assert car.up_z(data) > 0.99


def test_braking(sim):
    model, data, car = sim
    reset(model, data, car, speed=25 * KMH)
    x0 = car.pose(data)[0]
    stop_t: list[float] = []

    def on_step(k: int) -> None:
        if not stop_t and abs(car.speed(data)) < 1 * KMH:
            stop_t.append((k + 1) * 0.1)

    drive(model, data, car, lambda t: (-1.0, 0.0), 4.0, on_step=on_step)
    dist = car.pose(data)[0] - x0
    print(f"braking from 25 km/h: {dist:.2f} m, {stop_t[0]:.1f} s")
    assert stop_t and stop_t[0] <= 3.0
    assert dist < 8.0 and abs(car.speed(data)) < 1 * KMH


def test_straight_line(sim):
    model, data, car = sim
    reset(model, data, car, speed=25 * KMH, yaw=0.02)  # small initial heading error
    max_dev = [0.0]

    def ctrl(t: float) -> tuple[float, float]:
        yaw = car.pose(data)[2]
        return speed_p(car, data, 25 * KMH), float(np.clip(-2.0 * yaw, -1, 1))

    def on_step(k: int) -> None:
        max_dev[0] = max(max_dev[0], abs(car.pose(data)[1]))

    drive(model, data, car, ctrl, 100 / (25 * KMH), on_step=on_step)
    print(f"straight line: max lateral drift {max_dev[0]:.3f} m over 100 m")
    assert car.pose(data)[0] > 95.0 and max_dev[0] < 0.3
    assert abs(car.speed(data) - 25 * KMH) < 1 * KMH and abs(car.pose(data)[2]) < 0.01


def test_steer_left_and_speed_sign(sim):
    model, data, car = sim
    reset(model, data, car, speed=10 * KMH)
    drive(model, data, car, lambda t: (0.3, 1.0), 1.0)
    assert car.speed(data) > 0
    assert car.pose(data)[2] > 0.2 and car.pose(data)[1] > 0
    assert car.steering_angle(data) > math.radians(25)
    left, right = data.qpos[car.steer_qpos]
    assert left > right > 0  # Ackermann: the inner (left) wheel steers more
    reset(model, data, car, speed=10 * KMH, yaw=1.0)
    drive(model, data, car, lambda t: (0.3, -1.0), 1.0)
    assert car.pose(data)[2] < 0.8


def _max_tilt(model, data, car, ctrl, seconds: float, nstep: int = NSTEP) -> tuple[float, float]:
    """Worst tilt (rad) of the chassis z axis and highest chassis z reached while driving."""
    worst = [1.0, 0.0]

    def on_step(k: int) -> None:
        worst[0] = min(worst[0], car.up_z(data))
        worst[1] = max(worst[1], data.qpos[car.qpos_adr + 2])

    drive(model, data, car, ctrl, seconds, nstep=nstep, on_step=on_step)
    return math.acos(min(1.0, worst[0])), worst[1]


def test_circle(sim):
    model, data, car = sim
    v_ref = 20 * KMH
    reset(model, data, car, speed=v_ref)
    tilt, zmax = _max_tilt(model, data, car, lambda t: (speed_p(car, data, v_ref), 0.3), 15.0)
    yaw_rate = data.qvel[car.dof_adr + 5]
    radius = car.speed(data) / yaw_rate
    expected = car.cfg.wheelbase / math.tan(math.radians(0.3 * car.cfg.max_steer_deg))
    print(f"circle: radius {radius:.1f} m (kinematic {expected:.1f} m), tilt {math.degrees(tilt):.2f} deg")
    assert tilt < math.radians(5) and zmax < 0.05
    assert 0.8 * expected < radius < 1.3 * expected


@pytest.mark.parametrize("dt", [0.01, 0.005])
def test_slalom_does_not_flip(dt):
    model, data, car = build(dt=dt)
    reset(model, data, car, speed=30 * KMH)

    def ctrl(t: float) -> tuple[float, float]:
        return speed_p(car, data, 30 * KMH), 1.0 if int(t) % 2 == 0 else -1.0

    tilt, zmax = _max_tilt(model, data, car, ctrl, 10.0, nstep=round(0.1 / dt))
    print(f"slalom dt={dt}: max tilt {math.degrees(tilt):.1f} deg, max chassis z {zmax:.3f} m")
    assert tilt < math.radians(10) and zmax < 0.05
    assert np.all(np.isfinite(data.qpos)) and car.speed(data) > 20 * KMH


@pytest.mark.parametrize("dt", [0.01, 0.005])
def test_hard_braking_in_a_turn(dt):
    model, data, car = build(dt=dt)
    reset(model, data, car, speed=40 * KMH)
    drive(model, data, car, lambda t: (0.5, 0.5), 1.0, nstep=round(0.1 / dt))
    tilt, zmax = _max_tilt(model, data, car, lambda t: (-1.0, 0.5), 3.0, nstep=round(0.1 / dt))
    assert tilt < math.radians(10) and zmax < 0.05 and abs(car.speed(data)) < 1 * KMH


def test_settle_at_rest(sim):
    model, data, car = sim
    mujoco.mj_resetData(model, data)
    car.set_pose(data, 3.0, -2.0, 0.7)
    mujoco.mj_forward(model, data)
    zs: list[float] = []
    drive(model, data, car, lambda t: (0.0, 0.0), 1.0, nstep=1, on_step=lambda k: zs.append(data.qpos[2]))
    x, y, yaw = car.pose(data)
    assert math.hypot(x - 3.0, y + 2.0) < 0.01 and abs(yaw - 0.7) < 1e-3
    assert max(abs(z) for z in zs) < 0.05 and max(zs) < 0.005  # no bounce
    assert np.abs(data.qvel[car.dof_adr : car.dof_adr + 6]).max() < 0.01
    assert abs(car.speed(data)) < 0.01


def test_determinism():
    runs = []
    for _ in range(2):
        model, data, car = build()
        reset(model, data, car, speed=5.0)
        drive(model, data, car, lambda t: (0.5, math.sin(t)), 3.0)
        runs.append(data.qpos.copy())
    assert np.array_equal(runs[0], runs[1])


def test_set_pose_moving(sim):
    model, data, car = sim
    mujoco.mj_resetData(model, data)
    car.set_pose(data, 1.0, 2.0, 2.0, speed=8.0)
    mujoco.mj_forward(model, data)
    assert abs(car.speed(data) - 8.0) < 1e-9 and car.pose(data) == pytest.approx((1.0, 2.0, 2.0))
    drive(model, data, car, lambda t: (0.0, 0.0), 1.0)
    x, y, yaw = car.pose(data)
    along = (x - 1.0) * math.cos(2.0) + (y - 2.0) * math.sin(2.0)
    assert 7.5 < along < 8.1 and abs(yaw - 2.0) < 0.01  # rolls on, no skid at the start
    assert car.speed(data) > 7.6


def test_chassis_hits_obstacle_wheels_do_not():
    spec = mujoco.MjSpec()
    spec.nuser_geom = 1
    configure_physics(spec)
    box = mujoco.mjtGeom.mjGEOM_BOX
    spec.worldbody.add_geom(type=box, size=[100, 100, 1], pos=[0, 0, -1], contype=1, conaffinity=1)
    spec.worldbody.add_geom(name="wall", type=box, size=[0.2, 3, 1], pos=[8, 0, 1], contype=0, conaffinity=2)
    add_car(spec)
    model = spec.compile()
    data, car = mujoco.MjData(model), Car(model)
    wall = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "wall")
    reset(model, data, car, speed=3.0)
    hit = False
    for _ in range(30):
        car.apply_control(data, 0.3, 0.0)
        mujoco.mj_step(model, data, nstep=NSTEP)
        pairs = {(int(g1), int(g2)) for g1, g2 in data.contact.geom[: data.ncon]}
        assert not any(wall in p and (set(p) & set(car.wheel_geom_ids.tolist())) for p in pairs)
        hit |= any(wall in p and (set(p) & set(car.chassis_geom_ids.tolist())) for p in pairs)
    assert hit and car.pose(data)[0] < 8.0 - 2.25


def test_control_helpers_run_in_a_stepping_loop():
    """The per-step helpers work in a tight loop (their speed is measured in benchmarks/)."""
    model, data, car = build()
    reset(model, data, car, speed=5.0)
    n = 200
    t0 = time.perf_counter()
    for k in range(n):
        car.apply_control(data, 0.5, 0.3 if (k // 20) % 2 else -0.3)
        mujoco.mj_step(model, data, nstep=NSTEP)
        car.pose(data), car.speed(data)
    rate = n * NSTEP / (time.perf_counter() - t0)
    print(f"throughput: {rate:.0f} substeps/s ({1e6 * NSTEP / rate:.0f} us per 10-substep control step)")
    assert car.speed(data) > 0.0 and np.isfinite(data.qpos).all()


def _acceleration(sim, speed_kmh: float, command: float, seconds: float = 0.5) -> float:
    """Mean acceleration (m/s^2) over `seconds` of a constant throttle/brake command from `speed_kmh`."""
    model, data, car = sim
    reset(model, data, car, speed=speed_kmh * KMH)
    drive(model, data, car, lambda t: (0.0, 0.0), 0.1)
    v0 = car.speed(data)
    drive(model, data, car, lambda t: (command, 0.0), seconds)
    return (car.speed(data) - v0) / seconds


def test_brake_is_proportional_to_the_pedal_and_matches_the_throttle_near_zero(sim):
    """The brake's torque is the pedal's share whatever the speed, and a small brake slows the car about
    as much as the same small throttle speeds it up: zero-mean action noise then brakes little on
    average (a viscous brake reached full torque at 16 % pedal at 20 km/h: ~15x the throttle's slope)."""
    coast = _acceleration(sim, 20, 0.0)
    brake, throttle = _acceleration(sim, 20, -0.1) - coast, _acceleration(sim, 20, 0.1) - coast
    assert brake < 0 < throttle
    assert 0.5 < -brake / throttle < 2.0
    at_20, at_40 = _acceleration(sim, 20, -0.3), _acceleration(sim, 40, -0.3)
    assert at_20 == pytest.approx(at_40, rel=0.2)
    assert _acceleration(sim, 40, -1.0) < -7.0  # the full pedal still brakes hard


@pytest.mark.parametrize("decel", [1.0, 2.0, 4.0, 6.0])
def test_the_pedal_for_a_deceleration_brakes_the_car_that_hard(sim, decel):
    """`CarConfig.pedal_for_decel` inverts the brake's share: the pedal it gives slows the car from 30 km/h
    by about the deceleration asked (guidance.brake_reference asks a stop plan for it)."""
    cfg = CarConfig()
    pedal = float(cfg.pedal_for_decel(decel))
    assert cfg.brake_share(pedal) * cfg.full_brake_decel == pytest.approx(decel, rel=1e-3)
    got = -(_acceleration(sim, 30, -pedal) - _acceleration(sim, 30, 0.0))  # the brake's part
    assert got == pytest.approx(decel, rel=0.15)
    assert float(cfg.pedal_for_decel(50.0)) == 1.0 and float(cfg.pedal_for_decel(0.0)) == 0.0
