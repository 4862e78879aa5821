"""The paper's evaluation tables (COVLM-RL, Tables II and III: 10 episodes each on CARLA's Town02, seen in
training, and Town03, unseen), for printing beside our results. Values exactly as published."""

from __future__ import annotations

from covlm_mj.env.metrics import METRIC_COLUMNS

#: (paper town, method) -> metric -> value, in METRIC_COLUMNS order
_ROWS = {
    ("Town02", "rl"): (0.40, 1447.04, 144.70, 0.70, 21.48, 4.48, 0.69, 0.54, 5.03, 1.64),
    ("Town02", "mrl"): (0.10, 201.43, 20.14, 0.24, 18.84, 9.07, 0.33, 0.31, 3.95, 2.17),
    ("Town02", "covlm"): (0.70, 1458.95, 145.89, 0.78, 18.74, 3.34, 0.71, 0.63, 4.29, 1.20),
    ("Town03", "rl"): (0.20, 2070.93, 207.10, 0.53, 20.62, 4.22, 0.85, 0.49, 4.98, 1.54),
    ("Town03", "mrl"): (0.10, 1529.71, 152.97, 0.39, 24.24, 4.50, 0.63, 0.55, 4.76, 2.04),
    ("Town03", "covlm"): (0.70, 3468.47, 346.96, 0.88, 21.38, 3.25, 0.82, 0.64, 4.41, 1.33),
}
PAPER_RESULTS = {key: dict(zip(METRIC_COLUMNS, values, strict=True)) for key, values in _ROWS.items()}
PAPER_EPISODES = 10
#: our towns that stand for the paper's (CARLA's own maps imported, and the hand-made look-alikes)
PAPER_TOWN = {"carla_town02": "Town02", "town02": "Town02", "carla_town03": "Town03", "town03": "Town03"}


def paper_row(town: str, method: str) -> dict[str, float] | None:
    """The paper's metrics for the method in the CARLA town that `town` stands for, if it reports them."""
    return PAPER_RESULTS.get((PAPER_TOWN.get(town, ""), method))
