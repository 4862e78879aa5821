"""Traffic settings: density presets (as the CARLA code behind the paper: 0 / 20 / 40 vehicles) and
the parameters of NPC vehicles (IDM) and pedestrians."""

from __future__ import annotations

from dataclasses import dataclass, field

from covlm_mj.sim.traffic.idm import IDMParams
from covlm_mj.towns.network import RoadNetwork
from covlm_mj.towns.signals import SIGNAL_MODES

#: density -> (vehicles, pedestrians). Vehicles as VLM-RL's eval.py (`tf_num`); pedestrians alike.
DENSITIES: dict[str, tuple[int, int]] = {"empty": (0, 0), "regular": (20, 20), "dense": (40, 40)}
#: km of road lanes (not junction connectors) of the seen town, carla_town02, whose regular traffic the
#: per-lane-km densities express (tests/test_traffic_density.py checks it against the town file)
REFERENCE_LANE_KM = 2.112
#: density -> (vehicles, pedestrians) per km of road lane, scaled to each town's network: `matched` is the
#: seen town's regular traffic (20 and 20 on its 2.112 lane-km), so towns compare at equal crowding
PER_LANE_KM: dict[str, tuple[float, float]] = {
    "matched": (20 / REFERENCE_LANE_KM, 20 / REFERENCE_LANE_KM),
    "matched_dense": (40 / REFERENCE_LANE_KM, 40 / REFERENCE_LANE_KM),
}
DENSITY_NAMES = (*DENSITIES, *PER_LANE_KM)


def lane_km(network: RoadNetwork) -> float:
    """The km of road lanes of a town's network (where NPCs spawn and routes run)."""
    return sum(lane.length for lane in network.road_lanes()) / 1000.0


@dataclass(frozen=True)
class PedestrianParams:
    """Pedestrian walking and crossing behaviour."""

    speed: tuple[float, float] = (1.2, 1.5)  # m/s, drawn per pedestrian
    crosswalk_prob: float = 0.5  # chance to cross when passing a crosswalk
    jaywalk_rate: float = 0.002  # jaywalks started per pedestrian per second (away from crosswalks)
    clearance: float = 12.0  # m: no crossing starts while a vehicle is this close to the crossing line
    radius: float = 0.3
    height: float = 1.75

    def __post_init__(self) -> None:
        if not 0 < self.speed[0] <= self.speed[1]:
            raise ValueError(f"pedestrian speed must be (lo, hi) with 0 < lo <= hi, got {self.speed}")
        if not 0.0 <= self.crosswalk_prob <= 1.0 or self.jaywalk_rate < 0:
            raise ValueError("crosswalk_prob must be in [0, 1] and jaywalk_rate >= 0")


@dataclass(frozen=True)
class TrafficConfig:
    """How much traffic and how it behaves. `density`: a count preset (empty, regular, dense) or a
    per-lane-km one (matched, matched_dense); `n_vehicles` / `n_pedestrians` override either."""

    density: str = "regular"
    n_vehicles: int | None = None
    n_pedestrians: int | None = None
    jaywalk_rate: float | None = None  # overrides pedestrians.jaywalk_rate when set
    idm: IDMParams = field(default_factory=IDMParams)
    pedestrians: PedestrianParams = field(default_factory=PedestrianParams)
    vehicle_size: tuple[float, float, float] = (4.5, 1.8, 1.5)  # length, width, height (m)
    spawn_clearance: float = 20.0  # m: no NPC spawns this close to the ego's start
    spawn_spacing: float = 10.0  # m between candidate spawn slots along a lane
    horizon: float = 50.0  # m looked ahead for leaders, obstacles and junctions
    update_interval: int = 2  # control steps per traffic plan (leaders, junction rule, IDM); poses every step
    collision_radius: float | None = 12.0  # m: only bodies this close to the ego collide (None: all do)
    # traffic lights (covlm_mj.towns.signals): "auto" the town's, else lights by rule at its junctions;
    # "town" only the town's; "rule" by rule everywhere; "off" none
    lights: str = "auto"

    def __post_init__(self) -> None:
        if self.density not in DENSITY_NAMES:
            valid = ", ".join(DENSITY_NAMES)
            raise ValueError(f"unknown traffic density {self.density!r}; valid densities: {valid}")
        for name in ("n_vehicles", "n_pedestrians"):
            v = getattr(self, name)
            if v is not None and v < 0:
                raise ValueError(f"{name} must be >= 0, got {v}")
        if self.update_interval < 1:
            raise ValueError(f"update_interval must be >= 1, got {self.update_interval}")
        if self.jaywalk_rate is not None and self.jaywalk_rate < 0:
            raise ValueError(f"jaywalk_rate must be >= 0, got {self.jaywalk_rate}")
        if self.lights not in SIGNAL_MODES:
            raise ValueError(
                f"unknown traffic-light mode {self.lights!r}; allowed: {', '.join(SIGNAL_MODES)}"
            )

    @property
    def counts(self) -> tuple[int, int]:
        """(vehicles, pedestrians) after the overrides, for a density that does not depend on the town."""
        if self.density in PER_LANE_KM and (self.n_vehicles is None or self.n_pedestrians is None):
            raise ValueError(f"traffic density {self.density!r} scales with the town: use counts_in(network)")
        return self.counts_in(None)

    def counts_in(self, network: RoadNetwork | None) -> tuple[int, int]:
        """(vehicles, pedestrians) in a town after the overrides; a per-lane-km density (`matched`) is
        scaled to the km of `network`'s road lanes."""
        if self.density in PER_LANE_KM:
            km = lane_km(network) if network is not None else REFERENCE_LANE_KM
            nv, npd = (round(rate * km) for rate in PER_LANE_KM[self.density])
        else:
            nv, npd = DENSITIES[self.density]
        return (
            nv if self.n_vehicles is None else self.n_vehicles,
            npd if self.n_pedestrians is None else self.n_pedestrians,
        )

    @property
    def pedestrian_params(self) -> PedestrianParams:
        """Pedestrian parameters with the top-level `jaywalk_rate` override applied."""
        if self.jaywalk_rate is None:
            return self.pedestrians
        p = self.pedestrians
        return PedestrianParams(p.speed, p.crosswalk_prob, self.jaywalk_rate, p.clearance, p.radius, p.height)
